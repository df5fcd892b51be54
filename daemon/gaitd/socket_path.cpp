#include "daemon/gaitd/socket_path.hpp"

#include <cstdlib>
#include <sys/stat.h>
#include <unistd.h>

namespace gaitd::daemon {
namespace {

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr ? std::string(v) : std::string();
}

bool is_socket(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISSOCK(st.st_mode);
}

std::string user_fallback(unsigned uid) {
  return "/tmp/gaitd-" + std::to_string(uid) + "/gaitd.sock";
}

}  // namespace

SocketEnvironment SocketEnvironment::current() {
  SocketEnvironment e;
  e.gaitd_socket = env("GAITD_SOCKET");
  e.runtime_directory = env("RUNTIME_DIRECTORY");
  // systemd lists several directories separated by ':' when RuntimeDirectory= names several.
  if (const auto colon = e.runtime_directory.find(':'); colon != std::string::npos) e.runtime_directory.resize(colon);
  e.xdg_runtime_dir = env("XDG_RUNTIME_DIR");
  e.uid = static_cast<unsigned>(::getuid());
  return e;
}

std::string daemon_socket_path(const std::string& flag, const std::string& config, const SocketEnvironment& env) {
  if (!flag.empty()) return flag;
  if (!env.gaitd_socket.empty()) return env.gaitd_socket;
  if (!config.empty()) return config;
  if (!env.runtime_directory.empty()) return env.runtime_directory + "/gaitd.sock";
  if (env.uid == 0) return kSystemSocketPath;
  if (!env.xdg_runtime_dir.empty()) return env.xdg_runtime_dir + "/gaitd/gaitd.sock";
  return user_fallback(env.uid);
}

std::string client_socket_path(const std::string& flag, const SocketEnvironment& env) {
  if (!flag.empty()) return flag;
  if (!env.gaitd_socket.empty()) return env.gaitd_socket;
  if (env.uid != 0) {
    if (!env.xdg_runtime_dir.empty() && is_socket(env.xdg_runtime_dir + "/gaitd/gaitd.sock"))
      return env.xdg_runtime_dir + "/gaitd/gaitd.sock";
    if (is_socket(user_fallback(env.uid))) return user_fallback(env.uid);
  }
  return kSystemSocketPath;
}

}  // namespace gaitd::daemon
