// Default socket resolution: where gaitd listens, and that a client (gaitctl, the shipped C++
// client) finds it there (DESIGN.md §5).
#include "daemon/gaitd/socket_path.hpp"

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <gtest/gtest.h>
#include <optional>
#include <string>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>
#include <vector>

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

// A listening socket at `path`, its directories created; closed and removed with the object.
class ListeningSocket {
 public:
  explicit ListeningSocket(const std::string& path) : path_(path) {
    std::filesystem::create_directories(std::filesystem::path(path).parent_path());
    fd_ = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
    EXPECT_EQ(::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0)
        << path << ": " << std::strerror(errno);
    EXPECT_EQ(::listen(fd_, 1), 0);
  }
  ~ListeningSocket() {
    ::close(fd_);
    std::filesystem::remove(path_);
  }

 private:
  std::string path_;
  int fd_ = -1;
};

// The two halves of one rule: wherever gaitd listens without being told (no --socket, no config
// key), a client with the same environment resolves that path — and before gaitd listens there, it
// does not (the system service's socket instead).
TEST(SocketPath, TheClientFindsWhereTheDaemonListens) {
  const auto dir = std::filesystem::temp_directory_path() / ("gaitd-sockpath-" + std::to_string(::getpid()));
  // An uid nobody has, so /tmp/gaitd-UID belongs to this test.
  const unsigned uid = 3'000'000'000u + static_cast<unsigned>(::getpid() % 1'000'000);
  struct Case {
    const char* what;
    SocketEnvironment env;
  };
  std::vector<Case> cases;
  SocketEnvironment user;
  user.uid = uid;
  user.xdg_runtime_dir = (dir / "xdg").string();
  cases.push_back({"a user with XDG_RUNTIME_DIR", user});
  SocketEnvironment bare;
  bare.uid = uid;
  cases.push_back({"a user without XDG_RUNTIME_DIR", bare});
  SocketEnvironment unit = user;
  unit.runtime_directory = user.xdg_runtime_dir + "/gaitd";  // a systemd user unit, RuntimeDirectory=gaitd
  cases.push_back({"a systemd user unit", unit});
  SocketEnvironment chosen = user;
  chosen.gaitd_socket = (dir / "chosen.sock").string();
  cases.push_back({"GAITD_SOCKET", chosen});
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    const std::string listens = daemon_socket_path("", "", c.env);
    if (c.env.gaitd_socket.empty()) {
      EXPECT_EQ(client::resolve_socket_path("", c.env), client::kSystemSocket);
    }
    ListeningSocket daemon(listens);
    EXPECT_EQ(client::resolve_socket_path("", c.env), listens);
    // gaitctl's --socket is the client's explicit path, and the daemon's --socket the same flag.
    EXPECT_EQ(client::resolve_socket_path("/x.sock", c.env), daemon_socket_path("/x.sock", "", c.env));
  }
  // Root: the system service's path on both sides (no user path is looked for or made).
  SocketEnvironment root;
  root.uid = 0;
  root.xdg_runtime_dir = (dir / "xdg").string();
  EXPECT_EQ(daemon_socket_path("", "", root), client::kSystemSocket);
  EXPECT_EQ(client::resolve_socket_path("", root), client::kSystemSocket);
  std::filesystem::remove_all(dir);
  std::filesystem::remove_all(std::filesystem::path(client::fallback_socket_path(uid)).parent_path());
}

// Sets an environment variable for the scope, restoring what was there (other tests in this
// binary read the real environment).
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    ::setenv(name, value, 1);
  }
  ~ScopedEnv() {
    if (old_)
      ::setenv(name_, old_->c_str(), 1);
    else
      ::unsetenv(name_);
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

TEST(SocketPath, EnvironmentIsReadAsTheClientReadsIt) {
  const ScopedEnv socket("GAITD_SOCKET", "/e.sock");
  const ScopedEnv xdg("XDG_RUNTIME_DIR", "/run/user/77");
  const ScopedEnv runtime("RUNTIME_DIRECTORY", "/run/gaitd:/run/other");
  const SocketEnvironment env = SocketEnvironment::current();
  const client::SocketEnvironment seen = client::SocketEnvironment::current();
  EXPECT_EQ(env.gaitd_socket, seen.gaitd_socket);
  EXPECT_EQ(env.xdg_runtime_dir, seen.xdg_runtime_dir);
  EXPECT_EQ(env.uid, seen.uid);
  EXPECT_EQ(env.gaitd_socket, "/e.sock");
  EXPECT_EQ(env.runtime_directory, "/run/gaitd");
}

}  // namespace
}  // namespace gaitd::daemon
