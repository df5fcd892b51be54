// Default socket resolution, shared by gaitd and gaitctl (DESIGN.md §5).
#include "daemon/gaitd/socket_path.hpp"

#include <cstring>
#include <filesystem>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

namespace gaitd::daemon {
namespace {

TEST(SocketPath, DaemonPrecedence) {
  SocketEnvironment env;
  env.uid = 1000;
  env.xdg_runtime_dir = "/run/user/1000";
  EXPECT_EQ(daemon_socket_path("", "", env), "/run/user/1000/gaitd/gaitd.sock");
  env.runtime_directory = "/run/gaitd";
  EXPECT_EQ(daemon_socket_path("", "", env), "/run/gaitd/gaitd.sock");
  EXPECT_EQ(daemon_socket_path("", "/srv/cfg.sock", env), "/srv/cfg.sock");
  env.gaitd_socket = "/tmp/env.sock";
  EXPECT_EQ(daemon_socket_path("", "/srv/cfg.sock", env), "/tmp/env.sock");
  EXPECT_EQ(daemon_socket_path("/tmp/flag.sock", "/srv/cfg.sock", env), "/tmp/flag.sock");
}

TEST(SocketPath, DaemonFallbacks) {
  SocketEnvironment root;
  root.uid = 0;
  EXPECT_EQ(daemon_socket_path("", "", root), "/run/gaitd/gaitd.sock");
  SocketEnvironment user;
  user.uid = 1234;
  EXPECT_EQ(daemon_socket_path("", "", user), "/tmp/gaitd-1234/gaitd.sock");
}

TEST(SocketPath, ClientFindsTheUserDaemon) {
  const auto dir = std::filesystem::temp_directory_path() / ("gaitd-sockpath-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir / "gaitd");
  SocketEnvironment env;
  env.uid = 1000;
  env.xdg_runtime_dir = dir.string();
  // No user daemon: the system service's socket.
  EXPECT_EQ(client_socket_path("", env), "/run/gaitd/gaitd.sock");
  // A user daemon listening at the XDG path is found.
  const std::string path = (dir / "gaitd" / "gaitd.sock").string();
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0) << std::strerror(errno);
  EXPECT_EQ(client_socket_path("", env), path);
  EXPECT_EQ(client_socket_path("/x.sock", env), "/x.sock");
  env.gaitd_socket = "/env.sock";
  EXPECT_EQ(client_socket_path("", env), "/env.sock");
  ::close(fd);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace gaitd::daemon
