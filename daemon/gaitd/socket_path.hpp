#pragma once
// Where the Unix socket lives when nobody says (DESIGN.md §5). The daemon and every client resolve
// the same default so `gaitd &` followed by `gaitctl watch` just works, as a user and as a service.
#include <string>

namespace gaitd::daemon {

inline constexpr const char* kSystemSocketPath = "/run/gaitd/gaitd.sock";

// The environment the resolution reads, injected so tests need not change the process's.
struct SocketEnvironment {
  std::string gaitd_socket;       // $GAITD_SOCKET
  std::string runtime_directory;  // $RUNTIME_DIRECTORY (systemd RuntimeDirectory=; first entry)
  std::string xdg_runtime_dir;    // $XDG_RUNTIME_DIR
  unsigned uid = 0;

  static SocketEnvironment current();
};

// Daemon: --socket, then $GAITD_SOCKET, then [server] socket, then $RUNTIME_DIRECTORY/gaitd.sock
// (under systemd), /run/gaitd/gaitd.sock for root, $XDG_RUNTIME_DIR/gaitd/gaitd.sock for a user,
// /tmp/gaitd-UID/gaitd.sock as the last resort. Empty strings mean "not given".
std::string daemon_socket_path(const std::string& flag, const std::string& config, const SocketEnvironment& env);

// Client: --socket, then $GAITD_SOCKET, then the first of the user paths above that exists, then
// /run/gaitd/gaitd.sock (the system service).
std::string client_socket_path(const std::string& flag, const SocketEnvironment& env);

}  // namespace gaitd::daemon
