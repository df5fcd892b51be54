#include "daemon/gaitd/socket_path.hpp"

#include <cstdlib>

namespace gaitd::daemon {

SocketEnvironment SocketEnvironment::current() {
  SocketEnvironment e;
  static_cast<client::SocketEnvironment&>(e) = client::SocketEnvironment::current();
  if (const char* v = std::getenv("RUNTIME_DIRECTORY")) e.runtime_directory = v;
  // systemd lists several directories separated by ':' when RuntimeDirectory= names several.
  if (const auto colon = e.runtime_directory.find(':'); colon != std::string::npos) e.runtime_directory.resize(colon);
  return e;
}

std::string daemon_socket_path(const std::string& flag, const std::string& config, const SocketEnvironment& env) {
  if (!flag.empty()) return flag;
  if (!env.gaitd_socket.empty()) return env.gaitd_socket;
  if (!config.empty()) return config;
  if (!env.runtime_directory.empty()) return env.runtime_directory + "/gaitd.sock";
  if (env.uid == 0) return client::kSystemSocket;
  if (!env.xdg_runtime_dir.empty()) return client::user_socket_path(env.xdg_runtime_dir);
  return client::fallback_socket_path(env.uid);
}

}  // namespace gaitd::daemon
