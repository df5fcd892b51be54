#pragma once
// Where gaitd listens when nobody says (DESIGN.md §5). Clients find it with the shipped client's
// rule (proto/cpp/gaitd_client.hpp, client::resolve_socket_path); the places themselves — the
// system path, the XDG path, the /tmp fallback — are that header's functions, so `gaitd &` followed
// by `gaitctl watch` just works, as a user and as a service.
#include <string>

#include "proto/cpp/gaitd_client.hpp"

namespace gaitd::daemon {

// The environment the resolution reads ($GAITD_SOCKET, $XDG_RUNTIME_DIR and the uid, as a client
// reads them, plus systemd's), injected so tests need not change the process's.
struct SocketEnvironment : client::SocketEnvironment {
  std::string runtime_directory;  // $RUNTIME_DIRECTORY (systemd RuntimeDirectory=; first entry)

  static SocketEnvironment current();
};

// --socket, then $GAITD_SOCKET, then [server] socket, then $RUNTIME_DIRECTORY/gaitd.sock (under
// systemd), /run/gaitd/gaitd.sock for root, $XDG_RUNTIME_DIR/gaitd/gaitd.sock for a user,
// /tmp/gaitd-UID/gaitd.sock as the last resort. Empty strings mean "not given".
std::string daemon_socket_path(const std::string& flag, const std::string& config, const SocketEnvironment& env);

}  // namespace gaitd::daemon
