#include "daemon/gaitd/server.hpp"

#include <arpa/inet.h>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <grp.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <systemd/sd-daemon.h>
#include <type_traits>
#include <unistd.h>

#include "daemon/gaitd/logging.hpp"
#include "proto/messages/encode.hpp"

namespace gaitd::daemon {

struct Server::Listener {
  explicit Listener(asio::io_context& io) : acceptor(io), retry(io) {}
  asio::basic_socket_acceptor<asio::generic::stream_protocol> acceptor;
  // The accept retry after a failure. A member, not a timer its own handler keeps alive: such a handler,
  // still pending when the io_context is destroyed at exit, destroys its timer inside the destruction.
  asio::steady_timer retry;
  std::string description;
  bool activated = false;
  std::string own_path;  // a Unix socket file this process created (removed on stop)
  dev_t dev = 0;
  ino_t ino = 0;
  bool retry_pending = false;
  // accept() failing (EMFILE while descriptors run out): logged once, then counted and summarised.
  std::uint64_t failures = 0;  // since the first failure of this run of them
  std::uint64_t unlogged = 0;  // since the last line about them
  std::chrono::steady_clock::time_point failing_since, logged_at;
};

namespace {

std::shared_ptr<spdlog::logger> log() {
  return component_logger("server");
}

std::string errno_text(int e) {
  return std::strerror(e);
}

std::chrono::steady_clock::duration seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
}

Error io_error(const std::string& message) {
  return make_error(Errc::kIo, message);
}

bool is_loopback(const sockaddr_storage& ss) {
  if (ss.ss_family == AF_INET) {
    const auto& in = reinterpret_cast<const sockaddr_in&>(ss);
    return (ntohl(in.sin_addr.s_addr) >> 24) == 127;
  }
  if (ss.ss_family == AF_INET6) {
    const auto& in6 = reinterpret_cast<const sockaddr_in6&>(ss);
    return IN6_IS_ADDR_LOOPBACK(&in6.sin6_addr) != 0;
  }
  return false;
}

std::string describe_inet(const sockaddr_storage& ss) {
  char host[INET6_ADDRSTRLEN] = {};
  if (ss.ss_family == AF_INET) {
    const auto& in = reinterpret_cast<const sockaddr_in&>(ss);
    ::inet_ntop(AF_INET, &in.sin_addr, host, sizeof host);
    return std::string(host) + ":" + std::to_string(ntohs(in.sin_port));
  }
  const auto& in6 = reinterpret_cast<const sockaddr_in6&>(ss);
  ::inet_ntop(AF_INET6, &in6.sin6_addr, host, sizeof host);
  return "[" + std::string(host) + "]:" + std::to_string(ntohs(in6.sin6_port));
}

// Creates the missing directories above a socket path (the XDG case: $XDG_RUNTIME_DIR/gaitd).
// 0750: group members reach a 0660 socket, others do not even see it.
Expected<void> make_parent_directories(const std::filesystem::path& dir) {
  if (dir.empty()) return {};
  struct stat st {};
  if (::stat(dir.c_str(), &st) == 0) {
    if (!S_ISDIR(st.st_mode)) return io_error(dir.string() + " is not a directory");
    return {};
  }
  if (auto up = make_parent_directories(dir.parent_path()); !up) return up;
  if (::mkdir(dir.c_str(), 0750) != 0 && errno != EEXIST)
    return io_error("cannot create socket directory " + dir.string() + ": " + errno_text(errno));
  return {};
}

// A socket file left behind by a crashed daemon is replaced; one that answers belongs to a live
// server and is left alone; anything that is not a socket is never removed.
Expected<void> clear_stale_socket(const std::string& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return {};
    return io_error("cannot inspect " + path + ": " + errno_text(errno));
  }
  if (!S_ISSOCK(st.st_mode)) return io_error(path + " exists and is not a socket; not removing it");
  const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (probe < 0) return io_error("socket(): " + errno_text(errno));
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  const int r = ::connect(probe, reinterpret_cast<const sockaddr*>(&addr), sizeof addr);
  const int e = errno;
  ::close(probe);
  if (r == 0) return make_error(Errc::kBusy, "another server is already listening on " + path);
  if (e != ECONNREFUSED) return io_error("cannot probe existing socket " + path + ": " + errno_text(e));
  if (::unlink(path.c_str()) != 0 && errno != ENOENT)
    return io_error("cannot remove stale socket " + path + ": " + errno_text(errno));
  log()->info("removed stale socket {}", path);
  return {};
}

void set_keepalive(int fd) {
  // Detects TCP peers that vanished without a FIN (half-open connections) within about a minute.
  const int on = 1;
  const int idle = 30;
  const int interval = 10;
  const int count = 3;
  ::setsockopt(fd, SOL_SOCKET, SO_KEEPALIVE, &on, sizeof on);
  ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPIDLE, &idle, sizeof idle);
  ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPINTVL, &interval, sizeof interval);
  ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPCNT, &count, sizeof count);
}

// The line a backend's reply sends: its object, or the ERROR for the request (its id and cmd).
std::string reply_line(const proto::Request& request, BackendReply reply) {
  if (reply.error)
    return proto::encode_error(reply.error->code, reply.error->message, request.id, proto::command_name(request.body));
  return std::move(reply.line);
}

template <class... F>
struct Overloaded : F... {
  using F::operator()...;
};
template <class... F>
Overloaded(F...) -> Overloaded<F...>;

}  // namespace

Server::Server(asio::io_context& io, const ServerConfig& config, std::string socket_path, bool socket_path_explicit,
               Backend* backend)
    : io_(io),
      config_(config),
      socket_path_(std::move(socket_path)),
      socket_path_explicit_(socket_path_explicit),
      backend_(backend),
      started_(std::chrono::steady_clock::now()),
      stop_timer_(io) {}

Server::~Server() {
  stop_deferred();  // no job may reach the backend or a session after this
  stop_done_ = nullptr;
  accepting_events_.store(false);
  auto sessions = std::move(sessions_);
  sessions_.clear();
  for (auto& [id, session] : sessions) session->close(CloseReason::kServerStop, "server destroyed");
  close_listeners();
  Event e;
  while (events_.pop(e)) {
  }
}

Expected<void> Server::open() {
  if (auto r = adopt_activated(); !r) return r;
  bool have_unix = false;
  bool have_tcp = false;
  for (const auto& l : listeners_) {
    if (l->description.rfind("unix:", 0) == 0) have_unix = have_unix || l->description == "unix:" + socket_path_;
    if (l->description.rfind("tcp:", 0) == 0) have_tcp = true;
  }
  // An activated Unix socket replaces the default path; an explicitly configured path that systemd
  // did not pass is still created (socket activation must not make options silently ineffective).
  const bool activated_unix = std::any_of(listeners_.begin(), listeners_.end(),
                                          [](const auto& l) { return l->description.rfind("unix:", 0) == 0; });
  if (!have_unix && (socket_path_explicit_ || !activated_unix)) {
    if (auto r = open_unix(); !r) return r;
  }
  if (config_.tcp && !have_tcp) {
    if (auto r = open_tcp(); !r) return r;
  }
  for (auto& l : listeners_) {
    log()->info("listening on {}", l->description + (l->activated ? " (socket-activated)" : ""));
    accept(*l);
  }
  return {};
}

Expected<void> Server::adopt_activated() {
  const int n = sd_listen_fds(1);
  if (n < 0) return io_error("sd_listen_fds: " + errno_text(-n));
  for (int fd = SD_LISTEN_FDS_START; fd < SD_LISTEN_FDS_START + n; ++fd) {
    if (sd_is_socket(fd, AF_UNSPEC, SOCK_STREAM, 1) <= 0)
      return io_error("file descriptor " + std::to_string(fd) +
                      " passed by the service manager is not a listening stream socket (check ListenStream= "
                      "in gaitd.socket)");
    ::fcntl(fd, F_SETFD, FD_CLOEXEC);
    sockaddr_storage ss{};
    socklen_t len = sizeof ss;
    if (::getsockname(fd, reinterpret_cast<sockaddr*>(&ss), &len) != 0)
      return io_error("getsockname on activated socket: " + errno_text(errno));
    auto l = std::make_unique<Listener>(io_);
    l->activated = true;
    boost::system::error_code ec;
    if (ss.ss_family == AF_UNIX) {
      const auto& un = reinterpret_cast<const sockaddr_un&>(ss);
      const std::size_t path_len = len > offsetof(sockaddr_un, sun_path) ? len - offsetof(sockaddr_un, sun_path) : 0;
      std::string path(un.sun_path, strnlen(un.sun_path, path_len));
      l->description = "unix:" + path;
      if (!path.empty() && (path == socket_path_ || !socket_path_explicit_)) {
        // Options stay effective under socket activation: mode and group from [server] apply.
        if (auto r = apply_socket_options(path, true); !r) return r;
      } else if (!path.empty()) {
        log()->info("socket activation passed {}; the configured socket {} is served as well", path, socket_path_);
      }
      l->acceptor.assign(asio::generic::stream_protocol(AF_UNIX, SOCK_STREAM), fd, ec);
    } else if (ss.ss_family == AF_INET || ss.ss_family == AF_INET6) {
      if (!is_loopback(ss))
        return make_error(Errc::kInvalidArgument, "socket-activated TCP socket " + describe_inet(ss) +
                                                      " is not a loopback address; gaitd serves loopback only");
      l->description = "tcp:" + describe_inet(ss);
      l->acceptor.assign(asio::generic::stream_protocol(ss.ss_family, SOCK_STREAM), fd, ec);
    } else {
      return io_error("activated socket " + std::to_string(fd) + " has unsupported family " +
                      std::to_string(ss.ss_family));
    }
    if (ec) return io_error("cannot use activated socket " + l->description + ": " + ec.message());
    listeners_.push_back(std::move(l));
    activated_ = true;
  }
  return {};
}

Expected<void> Server::apply_socket_options(const std::string& path, bool activated) {
  // On an activated socket the service manager created the file; when it belongs to someone else
  // and differs from the configuration, say so instead of refusing to start.
  auto fail = [&](Error error) -> Expected<void> {
    if (!activated) return error;
    log()->warn("{} (set SocketMode=/SocketGroup= in gaitd.socket to match)", error.message);
    return {};
  };
  struct stat st {};
  const bool known = ::stat(path.c_str(), &st) == 0;
  if (!(known && (st.st_mode & 07777) == config_.socket_mode) && ::chmod(path.c_str(), config_.socket_mode) != 0)
    return fail(io_error("cannot set mode of " + path + " (server.socket_mode): " + errno_text(errno)));
  if (!config_.socket_group.empty()) {
    std::vector<char> buffer(16384);
    group grp{};
    group* found = nullptr;
    const int r = ::getgrnam_r(config_.socket_group.c_str(), &grp, buffer.data(), buffer.size(), &found);
    if (r != 0 || found == nullptr)
      return make_error(Errc::kNotFound, "server.socket_group: no group named \"" + config_.socket_group + "\"");
    if (!(known && st.st_gid == found->gr_gid) && ::chown(path.c_str(), static_cast<uid_t>(-1), found->gr_gid) != 0)
      return fail(io_error("cannot give " + path + " to group \"" + config_.socket_group +
                           "\" (server.socket_group): " + errno_text(errno)));
  }
  return {};
}

Expected<void> Server::open_unix() {
  const std::string& path = socket_path_;
  if (path.empty()) return make_error(Errc::kInvalidArgument, "empty socket path");
  if (path.size() >= sizeof(sockaddr_un::sun_path))
    return make_error(Errc::kInvalidArgument, "socket path " + path + " is longer than " +
                                                  std::to_string(sizeof(sockaddr_un::sun_path) - 1) + " bytes");
  if (auto r = make_parent_directories(std::filesystem::path(path).parent_path()); !r) return r;
  if (auto r = clear_stale_socket(path); !r) return r;
  auto l = std::make_unique<Listener>(io_);
  boost::system::error_code ec;
  const asio::generic::stream_protocol::endpoint endpoint{asio::local::stream_protocol::endpoint(path)};
  l->acceptor.open(endpoint.protocol(), ec);
  if (!ec) l->acceptor.bind(endpoint, ec);
  if (ec) return io_error("cannot create socket " + path + ": " + ec.message());
  // bind() creates the file with the process umask (normally stricter than 0660); the configured
  // mode and group are applied before listen(), so no client can connect in between.
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) {
    l->dev = st.st_dev;
    l->ino = st.st_ino;
  }
  l->own_path = path;
  l->description = "unix:" + path;
  listeners_.push_back(std::move(l));
  if (auto r = apply_socket_options(path, false); !r) return r;
  listeners_.back()->acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) return io_error("cannot listen on " + path + ": " + ec.message());
  return {};
}

Expected<void> Server::open_tcp() {
  boost::system::error_code ec;
  const auto address = asio::ip::make_address(config_.tcp_address, ec);
  if (ec) return make_error(Errc::kInvalidArgument, "server.tcp_address: " + ec.message());
  const asio::ip::tcp::endpoint tcp_endpoint(address, config_.tcp_port);
  const std::string where = (address.is_v6() ? "[" + config_.tcp_address + "]" : config_.tcp_address) + ":" +
                            std::to_string(config_.tcp_port);
  auto l = std::make_unique<Listener>(io_);
  const asio::generic::stream_protocol::endpoint endpoint(tcp_endpoint);
  l->acceptor.open(endpoint.protocol(), ec);
  if (!ec) l->acceptor.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) l->acceptor.bind(endpoint, ec);
  if (!ec) l->acceptor.listen(asio::socket_base::max_listen_connections, ec);
  // Only the configured address is tried: a host with IPv6 disabled is not broken by a default
  // "::1" listener it never asked for (peers.md B1, gpsd complaint 3).
  if (ec) return io_error("cannot listen on TCP " + where + " (server.tcp_address/tcp_port): " + ec.message());
  l->description = "tcp:" + where;
  listeners_.push_back(std::move(l));
  return {};
}

void Server::accept(Listener& listener) {
  listener.acceptor.async_accept([this, &listener](const boost::system::error_code& ec, ClientSession::Socket socket) {
    if (ec == asio::error::operation_aborted || !listener.acceptor.is_open() || stopping_) return;
    if (ec) {
      // EMFILE and friends: retry shortly instead of spinning on a failing accept.
      accept_failed(listener, ec);
      listener.retry.expires_after(kAcceptRetry);
      listener.retry.async_wait([this, &listener](const boost::system::error_code& e) {
        if (!e && listener.acceptor.is_open() && !stopping_) accept(listener);
      });
      return;
    }
    if (listener.failures > 0) {
      log()->info("accept on {} works again after {} failures in {:.1f} s", listener.description, listener.failures,
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - listener.failing_since).count());
      listener.failures = 0;
      listener.unlogged = 0;
    }
    on_accept(listener, std::move(socket));
    accept(listener);
  });
}

void Server::accept_failed(Listener& listener, const boost::system::error_code& ec) {
  // A retry every kAcceptRetry would be ten warnings a second for as long as descriptors stay
  // exhausted: the first failure is logged, then one line per kAcceptFailureLogPeriod with the count.
  const auto now = std::chrono::steady_clock::now();
  if (listener.failures++ == 0) {
    listener.failing_since = now;
    listener.logged_at = now;
    log()->warn("accept on {} failed: {}; retrying every {} ms, failures are counted and logged every {} s",
                listener.description, ec.message(), kAcceptRetry.count(), kAcceptFailureLogPeriod.count());
    return;
  }
  ++listener.unlogged;
  if (now - listener.logged_at < kAcceptFailureLogPeriod) return;
  log()->warn("accept on {} still failing: {} more failures in {:.0f} s ({})", listener.description, listener.unlogged,
              std::chrono::duration<double>(now - listener.logged_at).count(), ec.message());
  listener.logged_at = now;
  listener.unlogged = 0;
}

std::string Server::busy_line() const {
  return proto::encode_error(proto::ErrorCode::kBusy,
                             "too many clients (server.max_clients = " + std::to_string(config_.max_clients) + ")");
}

void Server::on_accept(Listener& listener, ClientSession::Socket socket) {
  if (sessions_.size() >= config_.max_clients) {
    totals_.rejected.fetch_add(1, std::memory_order_relaxed);
    const std::string line = busy_line();
    // Best effort, never blocking: the refused client learns why before the close.
    [[maybe_unused]] const ssize_t sent =
        ::send(socket.native_handle(), line.data(), line.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
    boost::system::error_code ec;
    socket.close(ec);
    log()->warn("refused a client on {}: {} clients connected (server.max_clients)", listener.description,
                sessions_.size());
    return;
  }
  std::string peer = listener.description;
  if (listener.description.rfind("tcp:", 0) == 0) {
    set_keepalive(socket.native_handle());
    boost::system::error_code ec;
    const auto remote = socket.remote_endpoint(ec);
    if (!ec) {
      sockaddr_storage ss{};
      std::memcpy(&ss, remote.data(), std::min<std::size_t>(remote.size(), sizeof ss));
      peer = "tcp:" + describe_inet(ss);
    }
  }
  add_client(std::make_unique<SocketStream>(std::move(socket)), std::move(peer));
}

bool Server::add_client(std::unique_ptr<SessionStream>&& stream, std::string peer) {
  if (sessions_.size() >= config_.max_clients || stopping_) {
    totals_.rejected.fetch_add(1, std::memory_order_relaxed);
    log()->warn("refused a client ({}): {} clients connected (server.max_clients)", peer, sessions_.size());
    return false;
  }
  const std::uint64_t id = next_id_++;
  auto session = std::make_shared<ClientSession>(*this, std::move(stream), id, config_, peer);
  sessions_.emplace(id, session);
  client_count_.store(sessions_.size(), std::memory_order_relaxed);
  totals_.connections.fetch_add(1, std::memory_order_relaxed);
  log()->debug("client {} connected ({})", id, peer);
  session->start();
  return true;
}

void Server::session_closed(ClientSession& session, CloseReason reason, std::string_view detail) {
  std::atomic<std::uint64_t>* counter = nullptr;
  switch (reason) {
    case CloseReason::kPeerClosed:
      counter = &totals_.closed_by_peer;
      break;
    case CloseReason::kIoError:
      counter = &totals_.closed_io_error;
      break;
    case CloseReason::kTooLong:
      counter = &totals_.closed_too_long;
      break;
    case CloseReason::kTimeout:
      counter = &totals_.closed_timeout;
      break;
    case CloseReason::kQueueFull:
      counter = &totals_.closed_queue_full;
      break;
    case CloseReason::kStuck:
      counter = &totals_.closed_stuck;
      break;
    case CloseReason::kServerStop:
      break;
  }
  if (counter != nullptr) counter->fetch_add(1, std::memory_order_relaxed);
  const auto c = session.counters(false);
  if (reason == CloseReason::kQueueFull || reason == CloseReason::kStuck || reason == CloseReason::kIoError) {
    log()->warn("client {} ({}) disconnected: {}{}{}; sent {} objects, dropped {} SAMPLE and {} other", session.id(),
                session.peer(), close_reason_name(reason), detail.empty() ? "" : ": ", detail, c.messages,
                c.dropped_samples, c.dropped_other);
  } else {
    log()->debug("client {} ({}) disconnected: {}{}{}", session.id(), session.peer(), close_reason_name(reason),
                 detail.empty() ? "" : ": ", detail);
  }
  if (iterating_) {
    closed_while_iterating_.push_back(session.id());
  } else {
    sessions_.erase(session.id());
    client_count_.store(sessions_.size(), std::memory_order_relaxed);
    watch_changed();
    if (stopping_ && sessions_.empty()) finish_stop();
  }
}

void Server::end_iteration() {
  iterating_ = false;
  if (closed_while_iterating_.empty()) return;
  for (std::uint64_t id : closed_while_iterating_) sessions_.erase(id);
  closed_while_iterating_.clear();
  client_count_.store(sessions_.size(), std::memory_order_relaxed);
  watch_changed();
  if (stopping_ && sessions_.empty()) finish_stop();
}

void Server::watch_changed() {
  std::uint32_t bits = tapped_classes_;
  bool profiles = false;
  for (const auto& [id, s] : sessions_) {
    if (!s->open() || !s->watching()) continue;
    bits |= s->watch().classes.bits();
    profiles = profiles || (s->watch().classes.contains(proto::ServerClass::kSegment) && s->watch().profile_points > 0);
  }
  watched_classes_.store(bits, std::memory_order_relaxed);
  profiles_watched_.store(profiles, std::memory_order_relaxed);
}

bool Server::watched(proto::ServerClass cls) const {
  return (watched_classes_.load(std::memory_order_relaxed) >> static_cast<unsigned>(cls)) & 1u;
}

bool Server::publish(Event event) {
  if (!enqueue(std::move(event))) return false;
  wake();
  return true;
}

bool Server::enqueue(Event event) {
  const bool distance = event.cls == proto::ServerClass::kDistance;
  auto drop = [&] {
    totals_.events_dropped.fetch_add(1, std::memory_order_relaxed);
    if (distance) totals_.distances_dropped.fetch_add(1, std::memory_order_relaxed);
    return false;
  };
  if (!accepting_events_.load(std::memory_order_acquire)) return drop();
  if (!events_.push(std::move(event))) {
    if (distance) log()->error("event hand-off full: a DISTANCE object was dropped (server thread stalled?)");
    return drop();
  }
  totals_.events.fetch_add(1, std::memory_order_relaxed);
  return true;
}

void Server::wake() {
  // One post for however many events arrive before the server thread looks (drain_events clears
  // the flag before it pops, so an event it does not see brings a post of its own).
  if (!drain_posted_.exchange(true, std::memory_order_acq_rel)) asio::post(io_, [this] { drain_events(); });
}

void Server::drain_events() {
  drain_posted_.store(false, std::memory_order_release);
  Event event;
  std::size_t handled = 0;
  while (events_.pop(event)) {
    dispatch(event);
    // Give clients' reads and writes a turn during a burst.
    if (++handled == 256) {
      wake();
      return;
    }
  }
}

void Server::attach(ServerExtension& extension) {
  extensions_.push_back(&extension);
  tapped_classes_ |= extension.tapped_classes().bits();
  watch_changed();
}

void Server::dispatch(Event& event) {
  const bool tapped = (tapped_classes_ >> static_cast<unsigned>(event.cls)) & 1u;
  if (sessions_.empty() && !tapped) return;
  const auto line = std::make_shared<const std::string>(std::move(event.line));
  std::vector<std::pair<std::uint32_t, std::shared_ptr<const std::string>>> profiles;
  iterating_ = true;
  for (const auto& [id, session] : sessions_) {
    if (!session->wants(event)) continue;
    std::shared_ptr<const std::string> profile_line;
    const std::uint32_t points = session->watch().profile_points;
    if (event.profile && points > 0) {
      for (const auto& [n, l] : profiles)
        if (n == points) profile_line = l;
      if (!profile_line) {
        const SegmentProfileData& p = *event.profile;
        const proto::SegmentProfile profile{.t0 = p.t0,
                                            .dt = p.dt,
                                            .acc = p.acc,
                                            .velocity = p.velocity,
                                            .position = p.position,
                                            .rest_window = p.rest_window,
                                            .rest_before = p.rest_before,
                                            .rest_before_mean = p.rest_before_mean,
                                            .rest_after = p.rest_after,
                                            .rest_after_mean = p.rest_after_mean};
        profile_line =
            std::make_shared<const std::string>(proto::encode_segment(p.event, event.stream, &profile, points, p.time));
        profiles.emplace_back(points, profile_line);
      }
    }
    session->deliver(event, line, profile_line);
  }
  end_iteration();
  // After the clients: their writes are under way before anything an extension wakes (the bridge's
  // network thread) competes with their readers for the cores.
  if (tapped)
    for (ServerExtension* extension : extensions_)
      if (extension->tapped_classes().contains(event.cls)) extension->offer(event, line);
}

std::string Server::handle(ClientSession& session, const proto::Request& request) {
  const auto now = std::chrono::system_clock::now();
  return std::visit(Overloaded{
                        [&](const proto::WatchRequest& w) {
                          session.set_watch(w);
                          watch_changed();
                          if (w.enable && backend_ != nullptr) backend_->client_watching();
                          proto::WatchState state;
                          state.enable = w.enable;
                          state.classes = w.classes;
                          state.streams = w.streams;
                          state.profile_points = w.profile_points;
                          state.sample_decimation = w.sample_decimation;
                          if (backend_ != nullptr)
                            for (std::string& name : backend_->stream_names())
                              if (w.streams.matches(name)) state.matched.push_back(std::move(name));
                          return proto::encode_watch(state, request.id);
                        },
                        [&](const proto::PingRequest&) { return proto::encode_pong(request.id, now); },
                        [&](const proto::StatsRequest&) {
                          proto::StatsState stats;
                          stats.uptime_s =
                              std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
                          for (const auto& [id, s] : sessions_)
                            if (s->open()) stats.clients.push_back(s->counters(id == session.id()));
                          if (backend_ != nullptr) backend_->fill_stats(stats);
                          for (const ServerExtension* extension : extensions_) extension->fill_stats(stats);
                          return proto::encode_stats(stats, request.id, now);
                        },
                        [&](const proto::CalibrateRequest& calibrate) -> std::string {
                          if (backend_ == nullptr) return no_backend_reply(request, calibrate, now);
                          BackendReply reply = backend_->handle(request);
                          // The requester gets the results too, watching or not (PROTOCOL.md
                          // calibrate): on the streams the calibration started on.
                          if (!reply.error) session.expect_calibrations(calibrate.ofi, reply.calibrating);
                          return reply_line(request, std::move(reply));
                        },
                        [&](const auto& other) -> std::string {
                          if (backend_ != nullptr) return reply_line(request, backend_->handle(request));
                          return no_backend_reply(request, other, now);
                        },
                    },
                    request.body);
}

bool Server::deferred(const proto::Request& request) const {
  const auto* record = std::get_if<proto::RecordRequest>(&request.body);
  return backend_ != nullptr && record != nullptr && record->action != proto::RecordAction::kStatus;
}

void Server::handle_deferred(std::shared_ptr<ClientSession> session, proto::Request request) {
  defer(std::move(request), [weak = std::weak_ptr<ClientSession>(session)](std::string reply) {
    if (auto s = weak.lock()) s->deferred_reply(std::move(reply));
  });
}

void Server::defer(proto::Request request, std::function<void(std::string)> reply) {
  asio::post(worker_, [this, reply = std::move(reply), request = std::move(request)]() mutable {
    std::string line = worker_open_.load(std::memory_order_acquire)
                           ? reply_line(request, backend_->handle(request))
                           : proto::encode_error(proto::ErrorCode::kFailed, "gaitd is stopping", request.id,
                                                 proto::command_name(request.body));
    asio::post(io_, [reply = std::move(reply), line = std::move(line)]() mutable { reply(std::move(line)); });
  });
}

void Server::run_request(proto::Request request, std::function<void(std::string)> reply) {
  if (deferred(request)) {
    defer(std::move(request), std::move(reply));
    return;
  }
  const auto now = std::chrono::system_clock::now();
  if (std::holds_alternative<proto::PingRequest>(request.body)) {
    reply(proto::encode_pong(request.id, now));
  } else if (backend_ != nullptr) {
    reply(reply_line(request, backend_->handle(request)));
  } else {
    reply(no_backend_reply(request, request.body, now));
  }
}

void Server::stop_deferred() {
  worker_open_.store(false, std::memory_order_release);
  worker_.join();
}

std::string Server::no_backend_reply(const proto::Request& request, const proto::RequestBody& body,
                                     proto::WallTime now) const {
  const std::string_view cmd = proto::command_name(body);
  if (std::holds_alternative<proto::DevicesRequest>(body))
    return proto::encode_devices(std::span<const proto::DeviceState>{}, request.id, now);
  if (const auto* record = std::get_if<proto::RecordRequest>(&body);
      record != nullptr && record->action == proto::RecordAction::kStatus)
    return proto::encode_record(proto::RecordState{}, request.id, now);
  if (std::holds_alternative<proto::RecordRequest>(body))
    return proto::encode_error(proto::ErrorCode::kFailed,
                               "nothing to record: gaitd runs without devices (configure [[device]] or start with "
                               "--simulate)",
                               request.id, cmd);
  return proto::encode_error(proto::ErrorCode::kNoStream, "no stream matches: gaitd runs without devices", request.id,
                             cmd);
}

void Server::close_listeners() {
  for (auto& l : listeners_) {
    boost::system::error_code ec;
    l->acceptor.close(ec);
    l->retry.cancel();
    if (!l->own_path.empty()) {
      // Remove only the file we created: a newer daemon may already own the path.
      struct stat st {};
      if (::lstat(l->own_path.c_str(), &st) == 0 && st.st_dev == l->dev && st.st_ino == l->ino)
        ::unlink(l->own_path.c_str());
      l->own_path.clear();
    }
  }
}

void Server::stop(std::function<void()> done) {
  if (stopping_) return;
  stopping_ = true;
  stop_done_ = std::move(done);
  // What the backend published before it stopped still goes out.
  drain_events();
  accepting_events_.store(false, std::memory_order_release);
  close_listeners();
  const std::string farewell = proto::encode_error(proto::ErrorCode::kFailed, "gaitd is stopping");
  iterating_ = true;
  for (const auto& [id, session] : sessions_)
    session->finish(farewell, config_.shutdown_flush_s, CloseReason::kServerStop);
  end_iteration();
  if (sessions_.empty()) {
    finish_stop();
    return;
  }
  // Sessions close themselves when flushed or at shutdown_flush_s; this is the backstop.
  stop_timer_.expires_after(seconds(config_.shutdown_flush_s + 0.5));
  stop_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (ec) return;
    auto sessions = sessions_;
    for (auto& [id, session] : sessions) session->close(CloseReason::kServerStop, "flush timed out");
    finish_stop();
  });
}

void Server::finish_stop() {
  if (!stop_done_) return;
  auto done = std::move(stop_done_);
  stop_done_ = nullptr;
  stop_timer_.cancel();
  done();
}

ServerTotals Server::totals() const {
  ServerTotals t;
  t.connections = totals_.connections.load(std::memory_order_relaxed);
  t.rejected = totals_.rejected.load(std::memory_order_relaxed);
  t.closed_by_peer = totals_.closed_by_peer.load(std::memory_order_relaxed);
  t.closed_io_error = totals_.closed_io_error.load(std::memory_order_relaxed);
  t.closed_too_long = totals_.closed_too_long.load(std::memory_order_relaxed);
  t.closed_timeout = totals_.closed_timeout.load(std::memory_order_relaxed);
  t.closed_queue_full = totals_.closed_queue_full.load(std::memory_order_relaxed);
  t.closed_stuck = totals_.closed_stuck.load(std::memory_order_relaxed);
  t.events = totals_.events.load(std::memory_order_relaxed);
  t.events_dropped = totals_.events_dropped.load(std::memory_order_relaxed);
  t.distances_dropped = totals_.distances_dropped.load(std::memory_order_relaxed);
  return t;
}

std::vector<std::string> Server::endpoints() const {
  std::vector<std::string> out;
  for (const auto& l : listeners_) out.push_back(l->description + (l->activated ? " (activated)" : ""));
  return out;
}

}  // namespace gaitd::daemon
