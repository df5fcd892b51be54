// The real gaitd binary with no devices, as systemd runs it: socket activation through
// systemd-socket-activate, sd_notify (READY, STATUS, WATCHDOG, STOPPING) caught on a NOTIFY_SOCKET
// datagram listener, options still applied to the activated socket, SIGTERM, exit codes.
#include <fcntl.h>
#include <fstream>
#include <gmock/gmock.h>
#include <signal.h>
#include <spawn.h>
#include <sstream>
#include <sys/stat.h>
#include <sys/wait.h>

#include "process.hpp"
#include "test_support.hpp"

namespace gaitd::daemon {
namespace {

using test::LineClient;
using test::Process;
using test::read_file;
using ::testing::HasSubstr;

std::string gaitd_binary() {
  return GAITD_BINARY;
}

// True once something accepts connections on `path` (the file appears before listen()).
bool can_connect(const std::string& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
  const bool ok = ::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0;
  ::close(fd);
  return ok;
}

// A NOTIFY_SOCKET: an AF_UNIX datagram socket collecting sd_notify messages.
class NotifyListener {
 public:
  explicit NotifyListener(const std::string& path) : path_(path) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
    if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0)
      ADD_FAILURE() << "bind " << path << ": " << std::strerror(errno);
  }
  ~NotifyListener() { ::close(fd_); }
  // Waits for a datagram containing `needle`; everything received is kept in log().
  bool wait_for(const std::string& needle, std::chrono::seconds timeout = std::chrono::seconds(30)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      if (log_.find(needle) != std::string::npos) return true;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 100) <= 0) continue;
      char buf[4096];
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n > 0) log_.append(buf, static_cast<std::size_t>(n)).append("\n");
    }
    return log_.find(needle) != std::string::npos;
  }
  // Takes every datagram already waiting.
  void drain() {
    char buf[4096];
    while (true) {
      const ssize_t n = ::recv(fd_, buf, sizeof buf, MSG_DONTWAIT);
      if (n <= 0) return;
      log_.append(buf, static_cast<std::size_t>(n)).append("\n");
    }
  }
  std::size_t count(const std::string& needle) const {
    std::size_t n = 0;
    for (std::size_t at = log_.find(needle); at != std::string::npos; at = log_.find(needle, at + 1)) ++n;
    return n;
  }
  const std::string& log() const { return log_; }

 private:
  std::string path_;
  int fd_ = -1;
  std::string log_;
};

class GaitdProcess : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = test::unique_temp_dir("process"); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  void write(const std::string& name, const std::string& text) const { std::ofstream(dir_ / name) << text; }
  // Runs gaitd to completion (usage and start-up errors), returns the exit code; output in `out`.
  int run_gaitd(std::vector<std::string> args, std::string& out) {
    args.insert(args.begin(), gaitd_binary());
    Process p(args, {"XDG_RUNTIME_DIR=" + dir_.string()}, path("gaitd.log"));
    const int code = p.wait();
    out = read_file(path("gaitd.log"));
    return code;
  }
  std::filesystem::path dir_;
};

TEST_F(GaitdProcess, SocketActivationAndNotify) {
  const char* activate = "/usr/bin/systemd-socket-activate";
  if (::access(activate, X_OK) != 0) GTEST_SKIP() << "systemd-socket-activate is not installed (package systemd)";
  // A port for the TCP listener that the configuration adds to the activated Unix socket.
  const int probe = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(probe, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  socklen_t len = sizeof addr;
  ::getsockname(probe, reinterpret_cast<sockaddr*>(&addr), &len);
  const int port = ntohs(addr.sin_port);
  ::close(probe);

  write("gaitd.toml", "[server]\nsocket_mode = 0o640\ntcp = true\ntcp_port = " + std::to_string(port) +
                          "\n[log]\nlevel = \"debug\"\n");
  NotifyListener notify(path("notify.sock"));
  const std::string socket = path("gaitd.sock");
  Process p({activate, "-l", socket, "-E", "NOTIFY_SOCKET=" + path("notify.sock"), "-E", "WATCHDOG_USEC=400000",
             gaitd_binary(), "--config", path("gaitd.toml"), "--socket", socket},
            {}, path("gaitd.log"));

  // systemd-socket-activate starts gaitd on the first connection, which waits in the backlog
  // meanwhile: a client that connects before the daemon runs is served, not refused.
  ASSERT_TRUE(test::eventually([&] { return can_connect(socket); })) << read_file(path("gaitd.log"));
  LineClient early = LineClient::unix_socket(socket);
  ASSERT_TRUE(notify.wait_for("READY=1")) << notify.log() << read_file(path("gaitd.log"));
  auto early_version = early.read_json();
  ASSERT_TRUE(early_version);
  EXPECT_EQ((*early_version)["class"], "VERSION");
  early.close();
  EXPECT_THAT(notify.log(), HasSubstr("STATUS=no devices, "));
  // Pinged at half of WATCHDOG_USEC from the server's loop.
  ASSERT_TRUE(test::eventually([&] {
    notify.drain();
    return notify.count("WATCHDOG=1") >= 3;
  })) << notify.log();

  // The activated socket is served, with [server] socket_mode applied.
  LineClient c = LineClient::unix_socket(socket);
  auto version = c.read_json();
  ASSERT_TRUE(version);
  EXPECT_EQ((*version)["class"], "VERSION");
  ASSERT_TRUE(c.request(R"({"cmd":"ping"})", "PONG"));
  struct stat st {};
  ASSERT_EQ(::stat(socket.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0640u);
  // The TCP option still works under socket activation (gpsd's complaint, peers.md B1).
  LineClient tcp = LineClient::tcp_loopback(static_cast<std::uint16_t>(port));
  auto tcp_version = tcp.read_json();
  ASSERT_TRUE(tcp_version);
  EXPECT_EQ((*tcp_version)["class"], "VERSION");
  // STATUS follows the client count.
  EXPECT_TRUE(notify.wait_for("STATUS=no devices, 2 clients", std::chrono::seconds(10))) << notify.log();

  p.signal(SIGTERM);
  EXPECT_TRUE(notify.wait_for("STOPPING=1")) << notify.log();
  EXPECT_EQ(p.wait(), 0) << read_file(path("gaitd.log"));
  auto bye = c.read_class("ERROR");
  ASSERT_TRUE(bye);
  EXPECT_THAT((*bye)["message"].get<std::string>(), HasSubstr("stopping"));
  // The service manager owns an activated socket file: gaitd leaves it.
  EXPECT_TRUE(std::filesystem::exists(socket));
  const std::string log = read_file(path("gaitd.log"));
  EXPECT_THAT(log, HasSubstr("socket-activated"));
}

TEST_F(GaitdProcess, RunsByHandAndStopsOnSigint) {
  const std::string socket = path("run/gaitd.sock");
  Process p({gaitd_binary(), "--socket", socket, "--foreground"}, {}, path("gaitd.log"));
  ASSERT_TRUE(test::eventually([&] { return can_connect(socket); })) << read_file(path("gaitd.log"));
  LineClient c = LineClient::unix_socket(socket);
  ASSERT_TRUE(c.read_json());
  auto devices = c.request(R"({"cmd":"devices"})", "DEVICES");
  ASSERT_TRUE(devices);
  EXPECT_TRUE((*devices)["devices"].empty());
  p.signal(SIGINT);
  EXPECT_EQ(p.wait(), 0);
  EXPECT_FALSE(std::filesystem::exists(socket)) << "socket file left behind";
}

TEST_F(GaitdProcess, ExitCodes) {
  std::string out;
  write("bad.toml", "[server]\nmax_clients = 0\n");
  EXPECT_EQ(run_gaitd({"--config", path("bad.toml")}, out), 2);
  EXPECT_THAT(out, HasSubstr("bad.toml:2:15: server.max_clients"));
  write("typo.toml", "[pipeline]\nprimray = \"msi\"\n");
  EXPECT_EQ(run_gaitd({"--config", path("typo.toml")}, out), 2);
  EXPECT_THAT(out, HasSubstr("unknown key 'pipeline.primray'"));
  EXPECT_EQ(run_gaitd({"--config", path("absent.toml")}, out), 3);
  EXPECT_THAT(out, HasSubstr("absent.toml"));
  EXPECT_EQ(run_gaitd({"--speed", "2"}, out), 2);
  EXPECT_THAT(out, HasSubstr("--speed"));
  EXPECT_EQ(run_gaitd({"--log-level", "chatty"}, out), 2);
  EXPECT_THAT(out, HasSubstr("--log-level"));
  EXPECT_EQ(run_gaitd({"--replay", path("absent.gaitcap")}, out), 3);
  EXPECT_THAT(out, HasSubstr("--replay"));
  EXPECT_EQ(run_gaitd({"--help"}, out), 0);
  EXPECT_EQ(run_gaitd({"--version"}, out), 0);

  // A live server already owns the socket: runtime failure, the message names the path.
  const std::string socket = path("busy.sock");
  Process first({gaitd_binary(), "--socket", socket}, {}, path("first.log"));
  ASSERT_TRUE(test::eventually([&] { return can_connect(socket); })) << read_file(path("first.log"));
  EXPECT_EQ(run_gaitd({"--socket", socket}, out), 1);
  EXPECT_THAT(out, HasSubstr(socket));
  first.signal(SIGTERM);
  EXPECT_EQ(first.wait(), 0);
}

}  // namespace
}  // namespace gaitd::daemon
