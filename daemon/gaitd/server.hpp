#pragma once
// The client-facing server (DESIGN.md §5, proto/PROTOCOL.md): one Asio thread, a Unix stream socket
// (plus optional loopback TCP, plus whatever systemd passed in with socket activation), NDJSON
// sessions, watch fan-out. It is also the EventSink through which the backend publishes: one bounded
// lock-free queue (event_queue.hpp), holding the events by value, hands them to the server thread —
// the only queue between a pipeline and the clients (the pipelines publish into it directly).
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/expected.hpp"
#include "daemon/config/config.hpp"
#include "daemon/gaitd/asio.hpp"
#include "daemon/gaitd/backend.hpp"
#include "daemon/gaitd/client_session.hpp"
#include "daemon/gaitd/event_queue.hpp"

namespace gaitd::daemon {

// Whole-server counters; readable from any thread.
struct ServerTotals {
  std::uint64_t connections = 0;  // accepted
  std::uint64_t rejected = 0;     // refused because max_clients were connected
  std::uint64_t closed_by_peer = 0;
  std::uint64_t closed_io_error = 0;
  std::uint64_t closed_too_long = 0;
  std::uint64_t closed_timeout = 0;
  std::uint64_t closed_queue_full = 0;
  std::uint64_t closed_stuck = 0;
  std::uint64_t events = 0;             // events handed to the server thread
  std::uint64_t events_dropped = 0;     // publish() refused: hand-off full or server stopped
  std::uint64_t distances_dropped = 0;  // of which DISTANCE objects (logged as errors)
};

// Something the server carries besides its clients (the MQTT bridge, the live view): it may see
// every object the server fans out, as the same encoded line, and adds its counters to STATS.
// Server thread only.
class ServerExtension {
 public:
  virtual ~ServerExtension() = default;
  // The classes offer() wants; they count as watched (EventSink::watched).
  virtual proto::ClassSet tapped_classes() const { return {}; }
  // An object of a tapped class, before any client gets it. Must not block.
  virtual void offer(const Event& /*event*/, const std::shared_ptr<const std::string>& /*line*/) {}
  virtual void fill_stats(proto::StatsState& /*stats*/) const {}
};

class Server final : public EventSink {
 public:
  // Capacity of the hand-off from backend threads (events, not bytes). At 3 streams × 512 Hz of
  // SAMPLE objects that is over 5 s of backlog if the server thread stalls.
  static constexpr std::size_t kEventQueueCapacity = 8192;
  // A failed accept (descriptors exhausted) is retried this often; the failures are logged at most
  // once per kAcceptFailureLogPeriod.
  static constexpr std::chrono::milliseconds kAcceptRetry{100};
  static constexpr std::chrono::seconds kAcceptFailureLogPeriod{10};

  // `backend` may be null (no devices); if not, it must outlive the server. `socket_path` is the
  // resolved Unix socket path (socket_path.hpp); `socket_path_explicit` says it came from --socket,
  // $GAITD_SOCKET or the config rather than the default (then a socket-activated Unix socket at
  // another path does not replace it).
  Server(asio::io_context& io, const ServerConfig& config, std::string socket_path, bool socket_path_explicit,
         Backend* backend);
  ~Server() override;
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Takes socket-activated listeners (sd_listen_fds), then creates every configured listener that
  // systemd did not pass: the Unix socket (parent directory created, stale file replaced, mode and
  // group applied — to activated sockets too) and loopback TCP if enabled. Starts accepting.
  // The message names the path or address that failed.
  Expected<void> open();

  // Graceful stop: stops accepting, removes the socket file it created, tells every client, lets
  // queues drain for shutdown_flush_s, closes them and calls `done` (on the server thread).
  void stop(std::function<void()> done);

  // EventSink (any thread).
  bool publish(Event event) override;
  bool enqueue(Event event) override;
  void wake() override;
  bool watched(proto::ServerClass cls) const override;
  bool profiles_watched() const override { return profiles_watched_.load(std::memory_order_relaxed); }

  // Server thread (called by sessions).
  std::string handle(ClientSession& session, const proto::Request& request);
  // Requests whose backend work waits on the disk (record start and stop: a file created and
  // synced, up to the recorder's 5 s bound) run on one worker thread, so the server thread never
  // waits for them and other clients are not held up. The reply comes back on the server thread
  // through ClientSession::deferred_reply.
  bool deferred(const proto::Request& request) const;
  void handle_deferred(std::shared_ptr<ClientSession> session, proto::Request request);
  // Lets the job in flight finish and refuses later ones ("gaitd is stopping"); before the
  // backend stops.
  void stop_deferred();
  void session_closed(ClientSession& session, CloseReason reason, std::string_view detail);
  // A client that reached the server another way than its listeners (a WebSocket of the live
  // view), served like any other. False when max_clients are connected: the caller tells the
  // client (busy_line()) and closes the stream, which is left with it.
  bool add_client(std::unique_ptr<SessionStream>&& stream, std::string peer);
  std::string busy_line() const;
  // A request that arrived without a session (the MQTT command topic): its reply is passed to
  // `reply` on the server thread, later if it waits on the disk (record start and stop).
  void run_request(proto::Request request, std::function<void(std::string)> reply);
  // Kept until the server is destroyed; server thread, before open().
  void attach(ServerExtension& extension);
  void watch_changed();
  const ServerConfig& config() const { return config_; }

  // Any thread (endpoints: after open(), before the server thread runs or on it).
  ServerTotals totals() const;
  std::size_t clients() const { return client_count_.load(std::memory_order_relaxed); }
  const std::string& socket_path() const { return socket_path_; }
  bool socket_activated() const { return activated_; }
  // "unix:/run/gaitd/gaitd.sock (activated)", "tcp:127.0.0.1:7040"; valid after open().
  std::vector<std::string> endpoints() const;

 private:
  struct Listener;
  Expected<void> adopt_activated();
  Expected<void> open_unix();
  Expected<void> open_tcp();
  Expected<void> apply_socket_options(const std::string& path, bool activated);
  void accept(Listener& listener);
  void accept_failed(Listener& listener, const boost::system::error_code& ec);
  void on_accept(Listener& listener, ClientSession::Socket socket);
  void drain_events();
  void dispatch(Event& event);
  void defer(proto::Request request, std::function<void(std::string)> reply);
  void end_iteration();
  void close_listeners();
  void finish_stop();
  std::string no_backend_reply(const proto::Request& request, const proto::RequestBody& body,
                               proto::WallTime now) const;

  asio::io_context& io_;
  const ServerConfig config_;
  const std::string socket_path_;
  const bool socket_path_explicit_;
  Backend* backend_;
  const std::chrono::steady_clock::time_point started_;

  std::vector<std::unique_ptr<Listener>> listeners_;
  bool activated_ = false;
  std::map<std::uint64_t, std::shared_ptr<ClientSession>> sessions_;
  // Sessions that closed while sessions_ was being iterated; erased by end_iteration().
  std::vector<std::uint64_t> closed_while_iterating_;
  bool iterating_ = false;
  std::uint64_t next_id_ = 1;
  std::atomic<std::size_t> client_count_{0};
  bool stopping_ = false;
  std::function<void()> stop_done_;
  asio::steady_timer stop_timer_;
  asio::thread_pool worker_{1};  // deferred requests, one at a time
  std::atomic<bool> worker_open_{true};

  // Backend → server hand-off.
  BoundedQueue<Event> events_{kEventQueueCapacity};
  std::atomic<bool> drain_posted_{false};
  std::atomic<bool> accepting_events_{true};
  std::atomic<std::uint32_t> watched_classes_{0};
  std::atomic<bool> profiles_watched_{false};
  std::vector<ServerExtension*> extensions_;
  std::uint32_t tapped_classes_ = 0;

  struct AtomicTotals {
    std::atomic<std::uint64_t> connections{0}, rejected{0}, closed_by_peer{0}, closed_io_error{0}, closed_too_long{0},
        closed_timeout{0}, closed_queue_full{0}, closed_stuck{0}, events{0}, events_dropped{0}, distances_dropped{0};
  } totals_;
};

}  // namespace gaitd::daemon
