// proto/cpp/gaitd_client.hpp against a tiny in-test server on a real Unix socket. The server
// answers with the real codec (parse_request and the encoders), so the client is tested against
// exactly the bytes gaitd writes.
#include <atomic>
#include <cerrno>
#include <functional>
#include <gtest/gtest.h>
#include <mutex>
#include <sys/socket.h>
#include <sys/un.h>
#include <thread>
#include <unistd.h>

#include "proto/cpp/gaitd_client.hpp"
#include "proto/messages/encode.hpp"
#include "proto/protocol_version.hpp"
#include "tests/unit/proto/capture_test_util.hpp"
#include "tests/unit/proto/message_fixtures.hpp"

namespace gaitd::proto {
namespace {

// The header is copied into labs' projects without gaitd's headers, so it states the protocol's
// constants itself; they must be gaitd's.
static_assert(client::kProtoMajor == kProtoMajor);
static_assert(client::kMaxLineBytes == kMaxLineBytes);

class TinyServer {
 public:
  explicit TinyServer(const std::filesystem::path& dir) : path_((dir / "gaitd.sock").string()) {
    listener_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::memcpy(addr.sun_path, path_.c_str(), path_.size() + 1);
    EXPECT_EQ(::bind(listener_, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
    EXPECT_EQ(::listen(listener_, 4), 0);
    thread_ = std::jthread([this] { serve(); });
  }
  ~TinyServer() {
    ::shutdown(listener_, SHUT_RDWR);
    ::close(listener_);
  }
  const std::string& path() const { return path_; }
  // Every line sent so far, as sent (the bytes a client must hand on unchanged).
  std::vector<std::string> sent() const {
    std::lock_guard lock(mutex_);
    return sent_;
  }

 private:
  void send_all(int fd, const std::string& s) {
    {
      std::lock_guard lock(mutex_);
      sent_.push_back(s.substr(0, s.size() - 1));
    }
    std::size_t sent = 0;
    while (sent < s.size()) {
      const ssize_t n = ::send(fd, s.data() + sent, s.size() - sent, MSG_NOSIGNAL);
      if (n <= 0) return;
      sent += static_cast<std::size_t>(n);
    }
  }

  void serve() {
    for (;;) {
      const int fd = ::accept4(listener_, nullptr, nullptr, SOCK_CLOEXEC);
      if (fd < 0) return;
      session(fd);
      ::close(fd);
    }
  }

  // One connection at a time: enough for these tests.
  void session(int fd) {
    send_all(fd, encode_version("test-release"));
    std::string buffer;
    char chunk[4096];
    for (;;) {
      const ssize_t n = ::recv(fd, chunk, sizeof chunk, 0);
      if (n <= 0) return;
      buffer.append(chunk, static_cast<std::size_t>(n));
      std::size_t newline;
      while ((newline = buffer.find('\n')) != std::string::npos) {
        const std::string line = buffer.substr(0, newline);
        buffer.erase(0, newline + 1);
        if (is_blank_line(line)) continue;
        if (!answer(fd, line)) return;
      }
      if (buffer.size() >= kMaxLineBytes) {
        send_all(fd, encode_error(ErrorCode::kTooLong, "line too long"));
        return;
      }
    }
  }

  bool answer(int fd, const std::string& line) {
    auto request = parse_request(line);
    if (!request) {
      send_all(fd, encode_request_error(request.error(), line));
      return true;
    }
    const std::string& id = request->id;
    if (std::holds_alternative<PingRequest>(request->body)) {
      send_all(fd, encode_pong(id, testing::fixture_time()));
    } else if (const auto* w = std::get_if<WatchRequest>(&request->body)) {
      core::SegmentResult r = testing::fixture_distance();
      send_all(fd, encode_distance(r, "mti-03700123/acc", std::nullopt));  // before the reply
      WatchState state{w->enable,         w->classes,           w->streams,
                       w->profile_points, w->sample_decimation, {"mti-03700123/acc"}};
      send_all(fd, encode_watch(state, id));
      r.segment = 18;
      send_all(fd, encode_distance(r, "mti-03700123/acc", std::nullopt));
    } else if (std::holds_alternative<DevicesRequest>(request->body)) {
      const DeviceState devices[] = {testing::fixture_device()};
      send_all(fd, encode_devices(devices, id, std::nullopt));
    } else if (std::holds_alternative<MarkRequest>(request->body)) {
      send_all(fd, encode_error(ErrorCode::kNoStream, "no stream matches", id, "mark"));
    } else if (const auto* rec = std::get_if<RecordRequest>(&request->body)) {
      RecordState state;
      state.status = rec->action == RecordAction::kStart ? RecordStatus::kRecording : RecordStatus::kStopped;
      state.name = rec->name;
      send_all(fd, encode_record(state, id, std::nullopt));
    } else if (std::holds_alternative<StatsRequest>(request->body)) {
      send_all(fd, encode_stats(testing::fixture_stats(), id, std::nullopt));
      return false;  // then hang up, to test the client's end of stream
    } else {
      send_all(fd, encode_calibrate({false, {"mti-03700123/acc"}}, id));
    }
    return true;
  }

  std::string path_;
  int listener_ = -1;
  mutable std::mutex mutex_;
  std::vector<std::string> sent_;
  std::jthread thread_;
};

// A listening Unix socket at `path` (its directory must exist); closed with the object.
class Listener {
 public:
  explicit Listener(const std::string& path) {
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0) << path << ": " << std::strerror(errno);
    EXPECT_EQ(::listen(fd_, 1), 0);
  }
  ~Listener() { ::close(fd_); }
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
};

TEST(CppClient, TalksToTheRealCodec) {
  capture::testing::TempDir dir;
  TinyServer server(dir.path());
  client::Client c(server.path(), std::chrono::milliseconds(5000));
  EXPECT_EQ(c.version()["release"], "test-release");
  EXPECT_EQ(c.version()["proto_major"], kProtoMajor);

  const auto pong = c.ping();
  EXPECT_EQ(pong["class"], "PONG");
  EXPECT_EQ(pong["id"], 1);
  EXPECT_EQ(pong["time"], "2024-05-01T12:34:56.789Z");

  const auto watch = c.watch({"DISTANCE"}, {"mti-*"}, 50);
  EXPECT_EQ(watch["class"], "WATCH");
  EXPECT_EQ(watch["classes"], nlohmann::json::array({"DISTANCE"}));
  EXPECT_EQ(watch["streams"], nlohmann::json::array({"mti-*"}));
  EXPECT_EQ(watch["profile"], 50);
  EXPECT_TRUE(c.has_pending());
  const auto first = c.read();  // arrived before the WATCH reply, kept in order
  EXPECT_EQ(first["class"], "DISTANCE");
  EXPECT_EQ(first["segment"], 17);
  EXPECT_EQ(c.read()["segment"], 18);

  const auto devices = c.devices();
  ASSERT_EQ(devices.size(), 1u);
  EXPECT_EQ(devices[0]["state"], "reconnecting");

  try {
    c.mark("trial 3");
    ADD_FAILURE() << "mark should have thrown";
  } catch (const client::Error& e) {
    EXPECT_EQ(e.code(), "no_stream");
    EXPECT_EQ(e.reply()["cmd"], "mark");
    EXPECT_EQ(e.reply()["id"], 4);  // ping 1, watch 2, devices 3, mark 4
  }
  EXPECT_EQ(c.calibrate({}, true)["class"], "CALIBRATE");
  EXPECT_EQ(c.record_start("s01")["state"], "recording");
  EXPECT_EQ(c.record_stop()["state"], "stopped");
  EXPECT_THROW(c.send({{"cmd", "mark"}, {"label", std::string(kMaxLineBytes, 'x')}}), std::invalid_argument);

  const auto stats = c.stats();
  EXPECT_EQ(stats["devices"][0]["device"], "mti-03700123");
  EXPECT_THROW(c.read(), client::ConnectionClosed);
}

TEST(CppClient, RefusesMissingDaemonAndOtherMajor) {
  capture::testing::TempDir dir;
  try {
    client::Client c((dir.path() / "absent.sock").string());
    ADD_FAILURE() << "connected to nothing";
  } catch (const client::ConnectionError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot connect to gaitd at"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("absent.sock"), std::string::npos);
    EXPECT_EQ(e.error_number(), ENOENT);  // for the caller's own hint ("is gaitd running?")
  }
  // A socket nobody listens on any more (a daemon that died) refuses.
  const std::string stale = (dir.path() / "stale.sock").string();
  { Listener gone(stale); }
  try {
    client::Client c(stale);
    ADD_FAILURE() << "connected to a dead socket";
  } catch (const client::ConnectionError& e) {
    EXPECT_EQ(e.error_number(), ECONNREFUSED);
  }
  // A server whose banner is not VERSION 1.x is refused.
  const std::string path = (dir.path() / "v2.sock").string();
  const int listener = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  ASSERT_EQ(::bind(listener, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  ASSERT_EQ(::listen(listener, 1), 0);
  std::jthread server([listener] {
    const int fd = ::accept(listener, nullptr, nullptr);
    const std::string banner = "{\"class\":\"VERSION\",\"release\":\"x\",\"proto_major\":2,\"proto_minor\":0}\n";
    (void)!::write(fd, banner.data(), banner.size());
    char c;
    (void)!::read(fd, &c, 1);
    ::close(fd);
  });
  try {
    client::Client c(path, std::chrono::milliseconds(5000));
    ADD_FAILURE() << "accepted protocol 2";
  } catch (const client::ConnectionError& e) {
    EXPECT_NE(std::string(e.what()).find("2.x"), std::string::npos) << e.what();
  }
  server.join();
  ::close(listener);
}

// One connection on a real socket, served by `script` (which gets the accepted descriptor).
class ScriptedServer {
 public:
  ScriptedServer(const std::filesystem::path& dir, std::function<void(int)> script)
      : path_((dir / "scripted.sock").string()), listener_(path_) {
    thread_ = std::jthread([this, script = std::move(script)] {
      const int fd = ::accept4(listener_.fd(), nullptr, nullptr, SOCK_CLOEXEC);
      if (fd < 0) return;
      script(fd);
      ::close(fd);
    });
  }
  ~ScriptedServer() {
    ::shutdown(listener_.fd(), SHUT_RDWR);  // wakes an accept nobody came to
    thread_.join();
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  Listener listener_;
  std::jthread thread_;
};

void send_text(int fd, const std::string& s) {
  (void)!::send(fd, s.data(), s.size(), MSG_NOSIGNAL);
}

// Waits until the client hangs up (its end of the test), so the server never closes first.
void wait_for_hangup(int fd) {
  char c;
  while (::recv(fd, &c, 1, 0) > 0) {
  }
}

TEST(CppClient, ObjectsKeepTheirLinesAsReceived) {
  capture::testing::TempDir dir;
  TinyServer server(dir.path());
  client::Client c(server.path(), std::chrono::milliseconds(5000));

  // The reply's line is the server's bytes: a JSON library would put "class" after "classes"
  // when it printed the object again.
  const client::ServerObject watch = c.request_object("watch", {{"classes", {"DISTANCE"}}});
  EXPECT_EQ(watch.cls(), "WATCH");
  EXPECT_EQ(watch.json["id"], 1);
  std::vector<std::string> sent = server.sent();  // VERSION, DISTANCE, WATCH, DISTANCE
  ASSERT_GE(sent.size(), 3u);
  EXPECT_EQ(watch.line, sent[2]);
  EXPECT_NE(watch.line, watch.json.dump());

  // The DISTANCE that came before the reply was kept with its line, and the one after it too.
  EXPECT_TRUE(c.has_pending());
  const client::ServerObject first = c.read_object();
  EXPECT_EQ(first.line, sent[1]);
  EXPECT_EQ(first.json["segment"], 17);
  const auto second = c.read_object_for(std::chrono::milliseconds(5000));
  ASSERT_TRUE(second.has_value());
  EXPECT_EQ(second->json["segment"], 18);
  EXPECT_EQ(second->line, server.sent().at(3));

  // An ERROR reply still throws, and carries its line.
  try {
    c.request_object("mark", {{"label", "x"}});
    ADD_FAILURE() << "mark should have thrown";
  } catch (const client::Error& e) {
    EXPECT_EQ(e.code(), "no_stream");
    sent = server.sent();
    EXPECT_EQ(e.line(), sent.back());
    EXPECT_EQ(e.reply()["id"], 2);
  }
}

TEST(CppClient, ReadsWithATimeoutAndToleratesCarriageReturns) {
  capture::testing::TempDir dir;
  std::atomic<bool> go{false};
  ScriptedServer server(dir.path(), [&](int fd) {
    // CRLF endings and blank lines are tolerated (PROTOCOL.md "FRAMING"); the key order is the
    // server's, whatever it is.
    send_text(fd, "{\"class\":\"VERSION\",\"release\":\"x\",\"proto_major\":1,\"proto_minor\":4}\r\n\r\n");
    send_text(fd, "{\"class\":\"MARK\",\"z\":1.50,\"a\":2}\r\n");
    for (int i = 0; i < 2000 && !go; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    send_text(fd, "{\"class\":\"RECORD\",\"state\":\"stopped\"}\n");
    wait_for_hangup(fd);
  });
  client::Client c(server.path(), std::chrono::milliseconds(5000));
  EXPECT_EQ(c.version()["proto_minor"], 4);
  const auto mark = c.read_object_for(std::chrono::milliseconds(5000));
  ASSERT_TRUE(mark.has_value());
  EXPECT_EQ(mark->line, "{\"class\":\"MARK\",\"z\":1.50,\"a\":2}");
  EXPECT_EQ(mark->json["a"], 2);
  // Nothing more until `go`: a read with a timeout says so instead of throwing or blocking.
  EXPECT_FALSE(c.read_object_for(std::chrono::milliseconds(50)).has_value());
  EXPECT_FALSE(c.read_object_for(std::chrono::milliseconds(0)).has_value());
  go = true;
  const auto record = c.read_object_for(std::chrono::milliseconds(5000));
  ASSERT_TRUE(record.has_value());
  EXPECT_EQ(record->cls(), "RECORD");
}

TEST(CppClient, ARequestWaitsForItsReplyAtMostTheTimeout) {
  // A server that chatters but never answers: every read gets data, the reply never comes. The
  // request gives up after the client's timeout in total, instead of waiting as long as the chatter.
  capture::testing::TempDir dir;
  std::atomic<bool> done{false};
  ScriptedServer server(dir.path(), [&](int fd) {
    send_text(fd, "{\"class\":\"VERSION\",\"release\":\"x\",\"proto_major\":1,\"proto_minor\":0}\n");
    while (!done) {
      send_text(fd, "{\"class\":\"DEVICE\",\"device\":\"d\",\"state\":\"connected\"}\n");
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  client::Client c(server.path(), std::chrono::milliseconds(300));
  try {
    c.request_object("ping");
    ADD_FAILURE() << "a reply that never came was returned";
  } catch (const client::ConnectionError& e) {
    EXPECT_NE(std::string(e.what()).find("no reply to 'ping' from gaitd within 0.3 s"), std::string::npos) << e.what();
    EXPECT_EQ(e.error_number(), 0);
  }
  done = true;
  // The chatter that came meanwhile was kept, in order, for read().
  EXPECT_EQ(c.read_object().cls(), "DEVICE");
}

TEST(CppClient, DefaultSocketPath) {
  EXPECT_EQ(client::default_socket_path("/x.sock"), "/x.sock");
  ::setenv("GAITD_SOCKET", "/env.sock", 1);
  EXPECT_EQ(client::default_socket_path(), "/env.sock");
  ::unsetenv("GAITD_SOCKET");
  capture::testing::TempDir dir;
  ::setenv("XDG_RUNTIME_DIR", dir.path().c_str(), 1);
  const bool user_fallback_exists = std::filesystem::exists(client::fallback_socket_path(::getuid()));
  if (!user_fallback_exists) {
    EXPECT_EQ(client::default_socket_path(), client::kSystemSocket);
  }
  std::filesystem::create_directory(dir.path() / "gaitd");
  const std::string user = (dir.path() / "gaitd" / "gaitd.sock").string();
  // A file that is not a socket is no daemon.
  capture::testing::write_bytes(user, {});
  if (!user_fallback_exists) {
    EXPECT_EQ(client::default_socket_path(), client::kSystemSocket);
  }
  std::filesystem::remove(user);
  {
    Listener daemon(user);
    EXPECT_EQ(client::default_socket_path(), user);
  }
  ::unsetenv("XDG_RUNTIME_DIR");
}

TEST(CppClient, ResolvesTheUserDaemonWithoutXdgRuntimeDir) {
  // gaitd started by a user without $XDG_RUNTIME_DIR listens at /tmp/gaitd-UID/gaitd.sock. An uid
  // nobody has, so the test owns that directory.
  client::SocketEnvironment env;
  env.uid = 3'000'000'000u + static_cast<unsigned>(::getpid() % 1'000'000);
  const std::filesystem::path socket = client::fallback_socket_path(env.uid);
  EXPECT_EQ(socket.string(), "/tmp/gaitd-" + std::to_string(env.uid) + "/gaitd.sock");
  std::filesystem::create_directories(socket.parent_path());
  EXPECT_EQ(client::resolve_socket_path("", env), client::kSystemSocket);
  {
    Listener daemon(socket.string());
    EXPECT_EQ(client::resolve_socket_path("", env), socket.string());
    // The XDG path comes first once a daemon listens there too.
    capture::testing::TempDir xdg;
    env.xdg_runtime_dir = xdg.path().string();
    EXPECT_EQ(client::resolve_socket_path("", env), socket.string());
    std::filesystem::create_directory(xdg.path() / "gaitd");
    Listener user(client::user_socket_path(env.xdg_runtime_dir));
    EXPECT_EQ(client::resolve_socket_path("", env), client::user_socket_path(env.xdg_runtime_dir));
    env.gaitd_socket = "/env.sock";
    EXPECT_EQ(client::resolve_socket_path("", env), "/env.sock");
    EXPECT_EQ(client::resolve_socket_path("/flag.sock", env), "/flag.sock");
  }
  std::filesystem::remove_all(socket.parent_path());
}

}  // namespace
}  // namespace gaitd::proto
