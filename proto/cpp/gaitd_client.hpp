#pragma once
// Header-only C++ client for the gaitd socket protocol (proto/PROTOCOL.md). Needs only POSIX and
// nlohmann/json, so it can be copied into a lab's own project.
//
//   gaitd::client::Client gaitd;                       // default socket, reads VERSION
//   gaitd.watch({"DISTANCE"}, {"shimmer3-*/accel_ln"});
//   for (;;) {
//     const nlohmann::json obj = gaitd.read();          // throws ConnectionClosed at the end
//     if (obj["class"] == "DISTANCE") std::cout << obj["stream"] << " " << obj.value("distance", 0.0) << "\n";
//   }
//
// Commands send one request with an "id" and return its reply; an ERROR reply throws
// gaitd::client::Error. Asynchronous objects that arrive while a command waits for its reply are
// kept and returned by read() first, in order. This is an application-side library: failures are
// exceptions (std::runtime_error subclasses), unlike gaitd's own real-time code.
//
// A tool that passes the server's output on (`gaitctl --format json`) reads ServerObject instead:
// read_object(), read_object_for(timeout) and request_object() give each object's line exactly as
// received next to its parse, because a JSON library re-serialising it would reorder keys and reprint
// numbers.
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <nlohmann/json.hpp>
#include <optional>
#include <poll.h>
#include <stdexcept>
#include <string>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>
#include <utility>
#include <vector>

namespace gaitd::client {

inline constexpr int kProtoMajor = 1;
inline constexpr std::size_t kMaxLineBytes = 64 * 1024;  // including the newline
inline constexpr const char* kSystemSocket = "/run/gaitd/gaitd.sock";

// One server object as received: its line (without the newline and a '\r' before it) and its parse.
struct ServerObject {
  std::string line;
  nlohmann::json json;
  std::string cls() const { return json.value("class", std::string()); }
};

// An ERROR object in reply to a request.
class Error : public std::runtime_error {
 public:
  explicit Error(nlohmann::json reply, std::string line = {})
      : std::runtime_error(reply.value("code", std::string("error")) + ": " + reply.value("message", std::string())),
        reply_(std::move(reply)),
        line_(std::move(line)) {}
  std::string code() const { return reply_.value("code", std::string()); }
  const nlohmann::json& reply() const { return reply_; }
  const std::string& line() const { return line_; }  // as received ("" when built from a parse only)

 private:
  nlohmann::json reply_;
  std::string line_;
};

// The server closed the connection.
class ConnectionClosed : public std::runtime_error {
 public:
  ConnectionClosed() : std::runtime_error("gaitd closed the connection") {}
};

// Connecting, sending or reading failed (no daemon, timeout, a line that is not JSON, …).
class ConnectionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
  ConnectionError(const std::string& what, int error_number) : std::runtime_error(what), errno_(error_number) {}
  // The errno of the system call that failed (ENOENT, ECONNREFUSED, EACCES from connect…); 0 for a
  // timeout or a protocol fault.
  int error_number() const { return errno_; }

 private:
  int errno_ = 0;
};

// Where gaitd listens when nobody says (PROTOCOL.md "FRAMING"). gaitd builds its own listening path
// from these same functions (daemon/gaitd/socket_path.cpp), so the two cannot drift apart.
inline std::string user_socket_path(const std::string& xdg_runtime_dir) {
  return xdg_runtime_dir + "/gaitd/gaitd.sock";  // a user's gaitd started by hand
}
inline std::string fallback_socket_path(unsigned uid) {
  return "/tmp/gaitd-" + std::to_string(uid) + "/gaitd.sock";  // a user's gaitd without $XDG_RUNTIME_DIR
}

// What the resolution reads, injected so a test need not change the process's environment.
struct SocketEnvironment {
  std::string gaitd_socket;     // $GAITD_SOCKET
  std::string xdg_runtime_dir;  // $XDG_RUNTIME_DIR
  unsigned uid = 0;

  static SocketEnvironment current() {
    SocketEnvironment e;
    if (const char* v = std::getenv("GAITD_SOCKET")) e.gaitd_socket = v;
    if (const char* v = std::getenv("XDG_RUNTIME_DIR")) e.xdg_runtime_dir = v;
    e.uid = static_cast<unsigned>(::getuid());
    return e;
  }
};

// The socket path as PROTOCOL.md "FRAMING" resolves it: explicit, $GAITD_SOCKET, the first of
// $XDG_RUNTIME_DIR/gaitd/gaitd.sock and /tmp/gaitd-UID/gaitd.sock that is a socket (a user's gaitd),
// /run/gaitd/gaitd.sock (the system service). A file that is not a socket is no daemon.
inline std::string resolve_socket_path(const std::string& explicit_path, const SocketEnvironment& env) {
  if (!explicit_path.empty()) return explicit_path;
  if (!env.gaitd_socket.empty()) return env.gaitd_socket;
  const auto is_socket = [](const std::string& path) {
    struct stat st {};
    return ::stat(path.c_str(), &st) == 0 && S_ISSOCK(st.st_mode);
  };
  if (!env.xdg_runtime_dir.empty() && is_socket(user_socket_path(env.xdg_runtime_dir)))
    return user_socket_path(env.xdg_runtime_dir);
  if (is_socket(fallback_socket_path(env.uid))) return fallback_socket_path(env.uid);
  return kSystemSocket;
}

inline std::string default_socket_path(const std::string& explicit_path = {}) {
  return resolve_socket_path(explicit_path, SocketEnvironment::current());
}

class Client {
 public:
  // Connects and reads the VERSION banner; `timeout` bounds every read, and a command's wait for its
  // reply in total (zero: wait forever).
  explicit Client(const std::string& path = {}, std::chrono::milliseconds timeout = std::chrono::milliseconds(0))
      : path_(default_socket_path(path)), timeout_(timeout) {
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    if (path_.size() >= sizeof(addr.sun_path)) throw ConnectionError("socket path too long: " + path_);
    std::memcpy(addr.sun_path, path_.c_str(), path_.size() + 1);
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw ConnectionError(std::string("socket: ") + std::strerror(errno), errno);
    if (::connect(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
      const int err = errno;
      ::close(fd_);
      fd_ = -1;
      throw ConnectionError("cannot connect to gaitd at " + path_ + ": " + std::strerror(err), err);
    }
    ServerObject banner = read_socket(read_deadline(), [&] { return "no answer from gaitd at " + path_; });
    if (banner.cls() != "VERSION") {
      close();
      throw ConnectionError(path_ + ": expected a VERSION banner, got: " + banner.line.substr(0, 200));
    }
    const int major = banner.json.value("proto_major", -1);
    if (major != kProtoMajor) {
      close();
      throw ConnectionError("gaitd at " + path_ + " speaks protocol " + std::to_string(major) +
                            ".x; this client speaks " + std::to_string(kProtoMajor) + ".x");
    }
    version_ = std::move(banner.json);
  }

  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;
  Client(Client&& other) noexcept { *this = std::move(other); }
  Client& operator=(Client&& other) noexcept {
    if (this != &other) {
      close();
      path_ = std::move(other.path_);
      timeout_ = other.timeout_;
      fd_ = std::exchange(other.fd_, -1);
      buffer_ = std::move(other.buffer_);
      pending_ = std::move(other.pending_);
      version_ = std::move(other.version_);
      next_id_ = other.next_id_;
    }
    return *this;
  }
  ~Client() { close(); }

  const nlohmann::json& version() const { return version_; }
  const std::string& path() const { return path_; }
  int fd() const { return fd_; }  // for the caller's own poll loop (check has_pending() first)
  bool has_pending() const { return !pending_.empty() || buffer_.find('\n') != std::string::npos; }

  // Sends one request object as one line; no reply is read.
  void send(const nlohmann::json& request) {
    std::string line = request.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    line.push_back('\n');
    if (line.size() > kMaxLineBytes)
      throw std::invalid_argument("request of " + std::to_string(line.size()) + " bytes exceeds the line limit");
    std::size_t sent = 0;
    while (sent < line.size()) {
      const ssize_t n = ::send(fd_, line.data() + sent, line.size() - sent, MSG_NOSIGNAL);
      if (n < 0) {
        if (errno == EINTR) continue;
        throw ConnectionError(std::string("send: ") + std::strerror(errno), errno);
      }
      sent += static_cast<std::size_t>(n);
    }
  }

  // The next server object: kept asynchronous objects first, then from the socket.
  nlohmann::json read() { return read_object().json; }

  // The same with the line as received, for a caller that passes it on byte for byte.
  ServerObject read_object() {
    if (auto kept = take_pending()) return std::move(*kept);
    return read_socket(read_deadline(), [&] { return "no data from gaitd at " + path_; });
  }

  // The next object if one is kept or arrives within `timeout` (zero: only what is here already),
  // else nullopt. For a loop that must wake up (a deadline of its own, a signal flag to look at).
  std::optional<ServerObject> read_object_for(std::chrono::milliseconds timeout) {
    if (auto kept = take_pending()) return kept;
    // Beyond a year is "forever" (and keeps now() + timeout from overflowing).
    if (timeout > std::chrono::hours(24 * 365)) return next_line(Clock::time_point::max());
    return next_line(Clock::now() + std::max(timeout, std::chrono::milliseconds(0)));
  }

  // Sends {"cmd":cmd, "id":n, fields…} and returns the reply with that id; throws Error on ERROR.
  nlohmann::json request(const std::string& cmd, nlohmann::json fields = nlohmann::json::object()) {
    return request_object(cmd, std::move(fields)).json;
  }

  // The same with the reply's line as received. Objects that arrive meanwhile are kept for read().
  ServerObject request_object(const std::string& cmd, nlohmann::json fields = nlohmann::json::object()) {
    const std::int64_t id = next_id_++;
    fields["cmd"] = cmd;
    fields["id"] = id;
    send(fields);
    const auto deadline = read_deadline();  // for the reply, however many other objects come first
    for (;;) {
      ServerObject reply = read_socket(deadline, [&] { return "no reply to '" + cmd + "' from gaitd"; });
      const auto it = reply.json.find("id");
      if (it != reply.json.end() && *it == id) {
        if (reply.cls() == "ERROR") throw Error(std::move(reply.json), std::move(reply.line));
        return reply;
      }
      pending_.push_back(std::move(reply));
    }
  }

  // Subscribes (replacing any previous watch); empty `classes` = the server's default set,
  // empty `streams` = every stream; profile: 0 none; decimation: every n-th SAMPLE.
  nlohmann::json watch(const std::vector<std::string>& classes, const std::vector<std::string>& streams = {},
                       std::optional<int> profile = std::nullopt, std::optional<int> sample_decimation = std::nullopt) {
    nlohmann::json f = nlohmann::json::object();
    if (!classes.empty()) f["classes"] = classes;
    if (!streams.empty()) f["streams"] = streams;
    if (profile) f["profile"] = *profile;
    if (sample_decimation) f["sample_decimation"] = *sample_decimation;
    return request("watch", std::move(f));
  }
  nlohmann::json unwatch() { return request("watch", {{"enable", false}}); }
  nlohmann::json devices() { return request("devices")["devices"]; }
  nlohmann::json mark(const std::string& label, const std::vector<std::string>& streams = {}) {
    nlohmann::json f = {{"label", label}};
    if (!streams.empty()) f["streams"] = streams;
    return request("mark", std::move(f));
  }
  nlohmann::json calibrate(const std::vector<std::string>& streams = {}, bool ofi = false) {
    nlohmann::json f = nlohmann::json::object();
    if (!streams.empty()) f["streams"] = streams;
    if (ofi) f["ofi"] = true;
    return request("calibrate", std::move(f));
  }
  nlohmann::json record_start(const std::string& name = {}) {
    nlohmann::json f = {{"action", "start"}};
    if (!name.empty()) f["name"] = name;
    return request("record", std::move(f));
  }
  nlohmann::json record_stop() { return request("record", {{"action", "stop"}}); }
  nlohmann::json record_status() { return request("record", {{"action", "status"}}); }
  nlohmann::json stats() { return request("stats"); }
  nlohmann::json ping() { return request("ping"); }

  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  using Clock = std::chrono::steady_clock;

  static std::string seconds_text(std::chrono::milliseconds d) {
    char text[32];
    std::snprintf(text, sizeof text, "%g s", static_cast<double>(d.count()) / 1000.0);
    return text;
  }

  Clock::time_point read_deadline() const {
    return timeout_.count() > 0 ? Clock::now() + timeout_ : Clock::time_point::max();
  }

  std::optional<ServerObject> take_pending() {
    if (pending_.empty()) return std::nullopt;
    ServerObject obj = std::move(pending_.front());
    pending_.pop_front();
    return obj;
  }

  // next_line() up to a deadline of the client's timeout; `what` says what did not come in time.
  template <class What>
  ServerObject read_socket(Clock::time_point deadline, const What& what) {
    auto obj = next_line(deadline);
    if (!obj) throw ConnectionError(what() + " within " + seconds_text(timeout_));
    return std::move(*obj);
  }

  // The next non-blank line from the socket, nullopt once `deadline` passed (max(): never).
  std::optional<ServerObject> next_line(Clock::time_point deadline) {
    for (;;) {
      const std::size_t newline = buffer_.find('\n');
      if (newline != std::string::npos) {
        ServerObject obj;
        obj.line = buffer_.substr(0, newline);
        buffer_.erase(0, newline + 1);
        if (!obj.line.empty() && obj.line.back() == '\r') obj.line.pop_back();
        if (obj.line.find_first_not_of(" \t\r") == std::string::npos) continue;
        obj.json = nlohmann::json::parse(obj.line, nullptr, false);
        if (obj.json.is_discarded() || !obj.json.is_object())
          throw ConnectionError("gaitd sent a line that is not a JSON object: " + obj.line.substr(0, 200));
        return obj;
      }
      if (buffer_.size() >= kMaxLineBytes)
        throw ConnectionError("gaitd sent a line longer than " + std::to_string(kMaxLineBytes) + " bytes");
      if (fd_ < 0) throw ConnectionClosed();
      if (deadline != Clock::time_point::max()) {
        const auto left = std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now()).count();
        pollfd p{fd_, POLLIN, 0};
        const int r = ::poll(&p, 1, static_cast<int>(std::clamp<std::int64_t>(left, 0, INT_MAX)));
        if (r < 0 && errno != EINTR) throw ConnectionError(std::string("poll: ") + std::strerror(errno), errno);
        if (r == 0 && Clock::now() >= deadline) return std::nullopt;
        if (r <= 0) continue;
      }
      char chunk[65536];
      const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
      if (n < 0) {
        if (errno == EINTR) continue;
        if (errno == ECONNRESET) throw ConnectionClosed();
        throw ConnectionError(std::string("recv: ") + std::strerror(errno), errno);
      }
      if (n == 0) throw ConnectionClosed();
      buffer_.append(chunk, static_cast<std::size_t>(n));
    }
  }

  std::string path_;
  std::chrono::milliseconds timeout_;
  int fd_ = -1;
  std::string buffer_;
  std::deque<ServerObject> pending_;
  nlohmann::json version_;
  std::int64_t next_id_ = 1;
};

}  // namespace gaitd::client
