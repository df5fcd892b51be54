#include "daemon/gaitctl/connection.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include "daemon/gaitctl/command.hpp"
#include "proto/protocol_version.hpp"

namespace gaitd::gaitctl {

Expected<Connection> Connection::open(const std::string& path) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.size() >= sizeof addr.sun_path) return make_error(Errc::kInvalidArgument, "socket path too long: " + path);
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return make_error(Errc::kIo, std::string("socket: ") + std::strerror(errno));
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    const int e = errno;
    ::close(fd);
    std::string hint;
    if (e == ENOENT || e == ECONNREFUSED) hint = " (is gaitd running? see docs/SERVICE.md)";
    if (e == EACCES) hint = " (join group gaitd to use the system service)";
    return make_error(Errc::kIo, "cannot connect to gaitd at " + path + ": " + std::strerror(e) + hint);
  }
  Connection c(fd, path);
  auto banner = c.read_socket(std::chrono::seconds(10));
  if (!banner) return banner.error();
  if (banner->cls() != "VERSION")
    return make_error(Errc::kProtocol, path + ": expected a VERSION banner, got: " + banner->line);
  const int major = banner->json.value("proto_major", -1);
  if (major != proto::kProtoMajor)
    return make_error(Errc::kUnsupported, "gaitd at " + path + " speaks protocol " + std::to_string(major) +
                                              ".x; this gaitctl speaks " + std::to_string(proto::kProtoMajor) + ".x");
  c.version_ = std::move(banner->json);
  return c;
}

Connection::Connection(Connection&& other) noexcept {
  *this = std::move(other);
}

Connection& Connection::operator=(Connection&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    path_ = std::move(other.path_);
    buffer_ = std::move(other.buffer_);
    kept_ = std::move(other.kept_);
    version_ = std::move(other.version_);
    next_id_ = other.next_id_;
  }
  return *this;
}

Connection::~Connection() {
  if (fd_ >= 0) ::close(fd_);
}

Expected<void> Connection::send_line(const std::string& line) {
  std::size_t sent = 0;
  while (sent < line.size()) {
    const ssize_t n = ::send(fd_, line.data() + sent, line.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0)
      return make_error(errno == EPIPE ? Errc::kClosed : Errc::kIo, std::string("send: ") + std::strerror(errno));
    sent += static_cast<std::size_t>(n);
  }
  return {};
}

Expected<ServerObject> Connection::read_socket(std::optional<std::chrono::milliseconds> timeout) {
  const auto deadline =
      timeout ? std::chrono::steady_clock::now() + *timeout : std::chrono::steady_clock::time_point::max();
  while (true) {
    const std::size_t newline = buffer_.find('\n');
    if (newline != std::string::npos) {
      ServerObject o;
      o.line = buffer_.substr(0, newline);
      buffer_.erase(0, newline + 1);
      if (!o.line.empty() && o.line.back() == '\r') o.line.pop_back();
      if (o.line.find_first_not_of(" \t") == std::string::npos) continue;
      o.json = Json::parse(o.line, nullptr, false);
      if (o.json.is_discarded() || !o.json.is_object())
        return make_error(Errc::kProtocol, "gaitd sent a line that is not a JSON object: " + o.line.substr(0, 200));
      return o;
    }
    if (buffer_.size() >= proto::kMaxLineBytes)
      return make_error(Errc::kProtocol,
                        "gaitd sent a line longer than " + std::to_string(proto::kMaxLineBytes) + " bytes");
    int wait_ms = -1;
    if (timeout) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return make_error(Errc::kTimeout, "no answer from gaitd at " + path_);
      wait_ms = static_cast<int>(left.count());
    }
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, wait_ms);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) return make_error(Errc::kIo, std::string("poll: ") + std::strerror(errno));
    if (r == 0) continue;
    char chunk[65536];
    const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n == 0 || (n < 0 && errno == ECONNRESET)) return make_error(Errc::kClosed, "gaitd closed the connection");
    if (n < 0) return make_error(Errc::kIo, std::string("recv: ") + std::strerror(errno));
    buffer_.append(chunk, static_cast<std::size_t>(n));
  }
}

Expected<ServerObject> Connection::read(std::optional<std::chrono::milliseconds> timeout) {
  if (!kept_.empty()) {
    ServerObject o = std::move(kept_.front());
    kept_.pop_front();
    return o;
  }
  return read_socket(timeout);
}

Expected<ServerObject> Connection::request(const std::string& cmd, Json fields, std::chrono::milliseconds timeout) {
  const std::int64_t id = next_id_++;
  Json request = Json::object();
  request["cmd"] = cmd;
  request["id"] = id;
  for (auto& [key, value] : fields.items()) request[key] = value;
  if (auto sent = send_line(request.dump(-1, ' ', false, Json::error_handler_t::replace) + "\n"); !sent)
    return sent.error();
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    auto o = read_socket(std::max(left, std::chrono::milliseconds(0)));
    if (!o) {
      if (o.error().code == Errc::kTimeout)
        return make_error(Errc::kTimeout, "no reply to '" + cmd + "' from gaitd within " +
                                              std::to_string(timeout.count() / 1000) + " s");
      return o;
    }
    const auto it = o->json.find("id");
    if (it != o->json.end() && *it == id) return o;
    kept_.push_back(std::move(*o));
  }
}

int report_error_reply(const std::string& cmd, const ServerObject& reply) {
  const std::string code = reply.json.value("code", std::string("error"));
  std::fprintf(stderr, "gaitctl: %s: %s: %s\n", cmd.c_str(), code.c_str(),
               reply.json.value("message", std::string()).c_str());
  return code == "bad_arg" || code == "bad_json" || code == "unknown_cmd" ? kExitUsage : kExitRuntime;
}

int report_failure(const std::string& what, const Error& error) {
  std::fprintf(stderr, "gaitctl: %s: %s\n", what.c_str(), error.message.c_str());
  return kExitRuntime;
}

}  // namespace gaitd::gaitctl
