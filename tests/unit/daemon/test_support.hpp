#pragma once
// Test helpers for the daemon tests: a blocking line client over a real socket, a scripted
// Backend at the backend boundary (a test double of the lead's device/pipeline backend, not of
// anything in the server), and a server running on its own thread.
#include <atomic>
#include <chrono>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <functional>
#include <gtest/gtest.h>
#include <mutex>
#include <netinet/in.h>
#include <nlohmann/json.hpp>
#include <optional>
#include <poll.h>
#include <random>
#include <string>
#include <sys/socket.h>
#include <sys/un.h>
#include <thread>
#include <unistd.h>
#include <vector>

#include "daemon/gaitd/backend.hpp"
#include "daemon/gaitd/server.hpp"
#include "proto/messages/encode.hpp"

namespace gaitd::daemon::test {

using Json = nlohmann::json;

inline std::filesystem::path unique_temp_dir(const std::string& tag) {
  static std::atomic<int> counter{0};
  auto dir = std::filesystem::temp_directory_path() /
             ("gaitd-" + tag + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// Open file descriptors of this process (leak checks).
inline std::size_t open_fd_count() {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator("/proc/self/fd")) ++n;
  return n;
}

// Polls `condition` until it holds or `timeout` passes; returns its final value. Used to wait for
// the server thread, never to assert on how long something took.
template <class F>
bool eventually(F condition, std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!condition()) {
    if (std::chrono::steady_clock::now() > deadline) return condition();
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

// A blocking client: one socket, a read buffer, lines out. Reads time out (no test hangs).
class LineClient {
 public:
  LineClient() = default;
  explicit LineClient(int fd) : fd_(fd) {}
  LineClient(LineClient&& o) noexcept : fd_(std::exchange(o.fd_, -1)), buffer_(std::move(o.buffer_)) {}
  LineClient& operator=(LineClient&& o) noexcept {
    close();
    fd_ = std::exchange(o.fd_, -1);
    buffer_ = std::move(o.buffer_);
    return *this;
  }
  ~LineClient() { close(); }

  static LineClient unix_socket(const std::string& path) {
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
      ADD_FAILURE() << "connect " << path << ": " << std::strerror(errno);
      ::close(fd);
      return LineClient();
    }
    return LineClient(fd);
  }

  static LineClient tcp_loopback(std::uint16_t port) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(port);
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
      ADD_FAILURE() << "connect 127.0.0.1:" << port << ": " << std::strerror(errno);
      ::close(fd);
      return LineClient();
    }
    return LineClient(fd);
  }

  bool valid() const { return fd_ >= 0; }
  int fd() const { return fd_; }

  bool send(std::string_view bytes) {
    while (!bytes.empty()) {
      const ssize_t n = ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return false;
      bytes.remove_prefix(static_cast<std::size_t>(n));
    }
    return true;
  }

  // The next line without '\n'; nullopt on EOF, error or timeout.
  std::optional<std::string> read_line(std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (true) {
      const std::size_t nl = buffer_.find('\n');
      if (nl != std::string::npos) {
        std::string line = buffer_.substr(0, nl);
        buffer_.erase(0, nl + 1);
        return line;
      }
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return std::nullopt;
      pollfd p{fd_, POLLIN, 0};
      const int r = ::poll(&p, 1, static_cast<int>(left.count()));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) return std::nullopt;
      char chunk[65536];
      const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
      if (n <= 0) return std::nullopt;
      buffer_.append(chunk, static_cast<std::size_t>(n));
    }
  }

  std::optional<Json> read_json(std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    auto line = read_line(timeout);
    if (!line) return std::nullopt;
    Json j = Json::parse(*line, nullptr, false);
    EXPECT_FALSE(j.is_discarded()) << "server sent invalid JSON: " << *line;
    return j;
  }

  // Reads objects until one of class `cls` arrives (others are skipped).
  std::optional<Json> read_class(std::string_view cls, std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (true) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return std::nullopt;
      auto j = read_json(left);
      if (!j) return std::nullopt;
      if ((*j)["class"] == cls) return j;
    }
  }

  // Sends one request line and returns the reply (skipping watch objects).
  std::optional<Json> request(const std::string& line, std::string_view reply_class) {
    if (!send(line + "\n")) return std::nullopt;
    return read_class(reply_class);
  }

  // True once the server closed the connection (EOF), draining what is left.
  bool closed_by_peer(std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    char chunk[65536];
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 100) <= 0) continue;
      const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
      if (n == 0) return true;
      if (n < 0) return errno == ECONNRESET;
      buffer_.append(chunk, static_cast<std::size_t>(n));
    }
    return false;
  }
  const std::string& buffered() const { return buffer_; }

  void shutdown_write() { ::shutdown(fd_, SHUT_WR); }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  int fd_ = -1;
  std::string buffer_;
};

// The scripted backend: fixed streams, canned replies, and events published on request from a
// thread of the test (as the lead's pipeline thread would).
class ScriptedBackend final : public Backend {
 public:
  explicit ScriptedBackend(std::vector<std::string> streams) : streams_(std::move(streams)) {}

  Expected<void> start(EventSink& sink) override {
    sink_.store(&sink);
    started_ = true;
    return {};
  }
  void stop() override { sink_.store(nullptr); }

  // Runs inside a record start/stop, before its reply: a test can hold the request there.
  std::function<void()> while_recording;
  // Set: a CALIBRATE reply's `calibrating` (the streams the requester is sent results on); its line
  // still names every stream.
  std::optional<std::vector<std::string>> calibrating;

  BackendReply handle(const proto::Request& request) override {
    if (std::holds_alternative<proto::RecordRequest>(request.body) && while_recording) {
      {
        const std::lock_guard lock(mutex_);
        handled_.push_back("record");
      }
      while_recording();
      proto::RecordState r;
      r.status = proto::RecordStatus::kRecording;
      r.name = "trial";
      return BackendReply::ok(proto::encode_record(r, request.id, std::nullopt));
    }
    const std::lock_guard lock(mutex_);
    handled_.push_back(std::string(proto::command_name(request.body)));
    if (std::holds_alternative<proto::DevicesRequest>(request.body)) {
      proto::DeviceState d;
      d.device = "mti-03700123";
      d.driver = "xsens-mti";
      d.port = "emulate:paper";
      d.status = proto::DeviceStatus::kStreaming;
      return BackendReply::ok(
          proto::encode_devices(std::span<const proto::DeviceState>(&d, 1), request.id, std::nullopt));
    }
    if (const auto* mark = std::get_if<proto::MarkRequest>(&request.body)) {
      proto::MarkInfo info;
      info.label = mark->label;
      for (const auto& s : streams_)
        if (mark->streams.matches(s)) info.streams.push_back(s);
      if (info.streams.empty()) return BackendReply::failed(proto::ErrorCode::kNoStream, "no stream");
      return BackendReply::ok(proto::encode_mark(info, request.id, std::nullopt));
    }
    if (const auto* cal = std::get_if<proto::CalibrateRequest>(&request.body)) {
      proto::CalibrateInfo info;
      info.ofi = cal->ofi;
      info.streams = streams_;
      BackendReply reply = BackendReply::ok(proto::encode_calibrate(info, request.id));
      // What the server acts on is the typed field, not the line (a test can make them differ).
      reply.calibrating = calibrating ? *calibrating : streams_;
      return reply;
    }
    if (std::holds_alternative<proto::RecordRequest>(request.body)) {
      proto::RecordState r;
      r.status = proto::RecordStatus::kRecording;
      r.name = "trial";
      return BackendReply::ok(proto::encode_record(r, request.id, std::nullopt));
    }
    return BackendReply::failed(proto::ErrorCode::kFailed, "unexpected");
  }

  std::vector<std::string> stream_names() const override { return streams_; }
  void fill_stats(proto::StatsState& stats) const override {
    proto::DeviceCounters d;
    d.device = "mti-03700123";
    d.frames = 1234;
    stats.devices.push_back(d);
    stats.pipeline = proto::PipelineCounters{};
    stats.pipeline->segments = 7;
  }
  BackendSummary summary() const override { return BackendSummary{1, 1, streams_.size(), false}; }

  EventSink* sink() const { return sink_.load(); }
  std::vector<std::string> handled() const {
    const std::lock_guard lock(mutex_);
    return handled_;
  }

  // Builders for the objects a pipeline publishes.
  static Event distance(const std::string& stream, std::uint32_t segment) {
    core::SegmentResult r;
    r.segment = segment;
    r.t_start = segment;
    r.t_end = segment + 1.5;
    r.duration = 1.5;
    r.samples = 181;
    for (core::Method m : core::kAllMethods) {
      auto& e = r.estimates[static_cast<std::size_t>(m)];
      e.method = m;
      e.present = true;
      e.distance = 0.1 + 0.001 * segment;
      e.vector = core::Vec3(0, 0, e.distance);
      e.noise = 0.002;
    }
    return Event{proto::ServerClass::kDistance, stream, proto::encode_distance(r, stream, std::nullopt), nullptr, {}};
  }
  static Event sample(const std::string& stream, double t) {
    core::CalibratedSample s;
    s.t = t;
    s.acc = core::Vec3(0.1, -0.2, 9.81);
    return Event{proto::ServerClass::kSample, stream, proto::encode_sample(s, stream), nullptr, {}};
  }

 private:
  std::vector<std::string> streams_;
  std::atomic<EventSink*> sink_{nullptr};
  bool started_ = false;
  mutable std::mutex mutex_;
  std::vector<std::string> handled_;
};

// A Server on its own io thread, for tests that talk to it over real sockets.
class ServerThread {
 public:
  ServerThread(const ServerConfig& config, const std::string& socket_path, Backend* backend)
      : guard_(asio::make_work_guard(io_)),
        server_(std::make_unique<Server>(io_, config, socket_path, true, backend)) {}
  ~ServerThread() { stop(); }

  Expected<void> open() {
    auto r = server_->open();
    if (r) thread_ = std::thread([this] { io_.run(); });
    return r;
  }
  // Graceful stop on the server thread; joins.
  void stop() {
    if (!thread_.joinable()) return;
    std::atomic<bool> done{false};
    asio::post(io_, [this, &done] { server_->stop([&done] { done = true; }); });
    eventually([&] { return done.load(); });
    guard_.reset();
    io_.stop();
    thread_.join();
  }
  Server& server() { return *server_; }
  asio::io_context& io() { return io_; }

 private:
  asio::io_context io_;
  asio::executor_work_guard<asio::io_context::executor_type> guard_;
  std::unique_ptr<Server> server_;
  std::thread thread_;
};

}  // namespace gaitd::daemon::test
