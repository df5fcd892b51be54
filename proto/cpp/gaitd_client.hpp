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
#include <cerrno>
#include <chrono>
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

// An ERROR object in reply to a request.
class Error : public std::runtime_error {
 public:
  explicit Error(nlohmann::json reply)
      : std::runtime_error(reply.value("code", std::string("error")) + ": " + reply.value("message", std::string())),
        reply_(std::move(reply)) {}
  std::string code() const { return reply_.value("code", std::string()); }
  const nlohmann::json& reply() const { return reply_; }

 private:
  nlohmann::json reply_;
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
  // Connects and reads the VERSION banner; `timeout` bounds every read (zero: wait forever).
  explicit Client(const std::string& path = {}, std::chrono::milliseconds timeout = std::chrono::milliseconds(0))
      : path_(default_socket_path(path)), timeout_(timeout) {
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    if (path_.size() >= sizeof(addr.sun_path)) throw ConnectionError("socket path too long: " + path_);
    std::memcpy(addr.sun_path, path_.c_str(), path_.size() + 1);
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw ConnectionError(std::string("socket: ") + std::strerror(errno));
    if (::connect(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
      const int err = errno;
      ::close(fd_);
      fd_ = -1;
      throw ConnectionError("cannot connect to gaitd at " + path_ + ": " + std::strerror(err));
    }
    version_ = read_line();
    if (version_.value("class", std::string()) != "VERSION") {
      close();
      throw ConnectionError("expected a VERSION banner, got " + version_.dump());
    }
    if (version_.value("proto_major", -1) != kProtoMajor) {
      close();
      throw ConnectionError("gaitd speaks protocol " + std::to_string(version_.value("proto_major", -1)) +
                            ".x, this client " + std::to_string(kProtoMajor) + ".x");
    }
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
        throw ConnectionError(std::string("send: ") + std::strerror(errno));
      }
      sent += static_cast<std::size_t>(n);
    }
  }

  // The next server object: kept asynchronous objects first, then from the socket.
  nlohmann::json read() {
    if (!pending_.empty()) {
      nlohmann::json obj = std::move(pending_.front());
      pending_.pop_front();
      return obj;
    }
    return read_line();
  }

  // Sends {"cmd":cmd, "id":n, fields…} and returns the reply with that id; throws Error on ERROR.
  nlohmann::json request(const std::string& cmd, nlohmann::json fields = nlohmann::json::object()) {
    const std::int64_t id = next_id_++;
    fields["cmd"] = cmd;
    fields["id"] = id;
    send(fields);
    for (;;) {
      nlohmann::json reply = read_line();
      const auto it = reply.find("id");
      if (it != reply.end() && *it == id) {
        if (reply.value("class", std::string()) == "ERROR") throw Error(std::move(reply));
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
  nlohmann::json read_line() {
    for (;;) {
      const std::size_t newline = buffer_.find('\n');
      if (newline != std::string::npos) {
        std::string line = buffer_.substr(0, newline);
        buffer_.erase(0, newline + 1);
        if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
        nlohmann::json obj = nlohmann::json::parse(line, nullptr, false);
        if (obj.is_discarded() || !obj.is_object())
          throw ConnectionError("gaitd sent a line that is not a JSON object");
        return obj;
      }
      if (buffer_.size() >= kMaxLineBytes) throw ConnectionError("gaitd sent a line longer than 64 KiB");
      if (fd_ < 0) throw ConnectionClosed();
      if (timeout_.count() > 0) {
        pollfd p{fd_, POLLIN, 0};
        const int r = ::poll(&p, 1, static_cast<int>(timeout_.count()));
        if (r == 0) throw ConnectionError("no data from gaitd within " + std::to_string(timeout_.count()) + " ms");
        if (r < 0 && errno != EINTR) throw ConnectionError(std::string("poll: ") + std::strerror(errno));
        if (r < 0) continue;
      }
      char chunk[65536];
      const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
      if (n < 0) {
        if (errno == EINTR) continue;
        if (errno == ECONNRESET) throw ConnectionClosed();
        throw ConnectionError(std::string("recv: ") + std::strerror(errno));
      }
      if (n == 0) throw ConnectionClosed();
      buffer_.append(chunk, static_cast<std::size_t>(n));
    }
  }

  std::string path_;
  std::chrono::milliseconds timeout_;
  int fd_ = -1;
  std::string buffer_;
  std::deque<nlohmann::json> pending_;
  nlohmann::json version_;
  std::int64_t next_id_ = 1;
};

}  // namespace gaitd::client
