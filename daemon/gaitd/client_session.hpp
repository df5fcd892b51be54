#pragma once
// One connected client (DESIGN.md §2 "a slow or stuck client never slows the pipeline or another
// client"). Runs entirely on the server thread; kept alive by its pending Asio operations and by
// the Server's table.
//
// Reading: lines bounded at proto::kMaxLineBytes (a longer one gets ERROR too_long and the
// connection closes); each started line must end within request_timeout_s of its first byte
// (half-open clients); requests are not read while the send queue is more than three quarters full
// (backpressure), again once it is down to half.
//
// Sending: a queue bounded at client_queue_bytes. SAMPLE objects are queued only while the queue is
// at most half full, so a client that reads slower than its SAMPLE stream loses SAMPLEs, not
// DISTANCEs; other watch objects are dropped when the queue is full (after the queued SAMPLEs, oldest
// first); the client is told with OVERFLOW. A DISTANCE or a reply that cannot be queued disconnects
// the client instead of being lost. A congested queue (more than half full, or a SAMPLE dropped) whose
// client takes no byte for stuck_timeout_s disconnects it: it stopped reading.
#include <array>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "daemon/config/config.hpp"
#include "daemon/gaitd/asio.hpp"
#include "daemon/gaitd/backend.hpp"
#include "daemon/gaitd/session_stream.hpp"
#include "proto/messages/request.hpp"
#include "proto/messages/state.hpp"

namespace gaitd::daemon {

class Server;

// Why a session ended (counted in ServerTotals, logged).
enum class CloseReason : std::uint8_t {
  kPeerClosed,  // EOF or reset from the client
  kIoError,
  kTooLong,    // request line over the limit
  kTimeout,    // a started request line was not finished in time
  kQueueFull,  // a DISTANCE or reply did not fit the send queue
  kStuck,      // the send queue stayed congested beyond stuck_timeout_s
  kServerStop,
};
std::string_view close_reason_name(CloseReason reason);

class ClientSession : public std::enable_shared_from_this<ClientSession> {
 public:
  using Socket = asio::generic::stream_protocol::socket;

  // `server` and `config` must outlive the session's handlers (the Server closes every session
  // before it goes away).
  ClientSession(Server& server, Socket socket, std::uint64_t id, const ServerConfig& config, std::string peer);
  // Over another stream (a WebSocket of the live view): the same rules.
  ClientSession(Server& server, std::unique_ptr<SessionStream> stream, std::uint64_t id, const ServerConfig& config,
                std::string peer);
  ClientSession(const ClientSession&) = delete;
  ClientSession& operator=(const ClientSession&) = delete;

  // Sends VERSION and starts reading.
  void start();

  // A watch object for this client, which the caller has checked it wants() (the server's
  // dispatch does, once per client and object). `line` is shared by every client;
  // `profile_line` re-encodes a SEGMENT with this client's profile decimation (may be null).
  void deliver(const Event& event, const std::shared_ptr<const std::string>& line,
               const std::shared_ptr<const std::string>& profile_line);
  bool wants(const Event& event) const;

  // Graceful end: no more reading; `farewell` (a complete line, may be empty) is queued last and
  // everything queued drains for at most `flush_s`, then the socket closes.
  void finish(std::string farewell, double flush_s, CloseReason reason);
  // Immediate end.
  void close(CloseReason reason, std::string_view detail);

  std::uint64_t id() const { return id_; }
  bool open() const { return state_ == State::kOpen; }
  // The reply to a request the server ran off its thread (Server::handle_deferred); the requests
  // that followed it were held and are handled now, so replies keep request order.
  void deferred_reply(std::string line);
  const proto::WatchRequest& watch() const { return watch_; }
  bool watching() const { return watch_.enable && watching_; }
  void set_watch(const proto::WatchRequest& watch);
  // The client asked for a calibration of these streams: it receives their CALIBRATION results of
  // that kind, watching or not, until each stream's successful one.
  void expect_calibrations(bool ofi, const std::vector<std::string>& streams);
  proto::ClientCounters counters(bool self) const;
  const std::string& peer() const { return peer_; }

 private:
  enum class State : std::uint8_t { kOpen, kDraining, kClosed };
  enum class Priority : std::uint8_t { kSample, kLossy, kMust };

  struct Outgoing {
    std::shared_ptr<const std::string> line;  // null: the OVERFLOW placeholder, encoded when sent
    proto::ServerClass cls = proto::ServerClass::kDistance;
  };

  bool requested(const Event& event) const;  // a CALIBRATION result this client asked for
  void enqueue(std::shared_ptr<const std::string> line, proto::ServerClass cls, Priority priority);
  void reply(std::string line, bool is_error);
  void count_drop(proto::ServerClass cls, std::uint64_t count);
  void enter_congestion();
  void schedule_stuck_check();
  void check_stuck();
  // Bytes written to the socket that its peer has not read yet (SIOCOUTQ), -1 if unknown.
  long unread_by_peer();
  // Drops queued (not yet written) SAMPLE objects, oldest first, until `bytes` more fit.
  void make_room(std::size_t bytes);
  void start_write();
  void on_written(const boost::system::error_code& ec, std::size_t bytes);
  void start_read();
  void on_read(const boost::system::error_code& ec, std::size_t bytes);
  void consume(std::string_view chunk);  // splits lines, handles them, reads on
  void handle_line(std::string_view line);
  void update_congestion();
  void arm_request_timer();
  void disarm_request_timer();
  // Reading stops while the queue is over the pause mark, and what was read stays in held_.
  bool over_pause_mark() const;
  void resume_reading();
  std::size_t unsent_in_flight() const;

  Server& server_;
  std::unique_ptr<SessionStream> stream_;
  const std::uint64_t id_;
  const ServerConfig& config_;
  std::string peer_;
  State state_ = State::kOpen;
  CloseReason finish_reason_ = CloseReason::kServerStop;
  const std::int64_t connected_ns_;

  // Reading.
  std::array<char, 16384> read_buffer_{};
  std::string partial_;  // the unfinished line so far (≤ kMaxLineBytes)
  bool reading_ = false;
  bool read_paused_ = false;
  bool awaiting_ = false;  // a deferred request's reply is outstanding: no reading, later lines held
  std::string held_;       // what followed that request (or the pause) in its read
  asio::steady_timer request_timer_;
  std::uint64_t request_timer_generation_ = 0;
  bool request_timer_armed_ = false;

  // Sending.
  std::deque<Outgoing> queue_;
  std::vector<std::shared_ptr<const std::string>> in_flight_;  // the batch being written
  std::size_t in_flight_next_ = 0;                             // its first line not fully written
  std::size_t in_flight_offset_ = 0;                           // bytes of that line already written
  std::vector<asio::const_buffer> buffers_;
  std::size_t queued_bytes_ = 0;  // queue_ + the unwritten part of in_flight_
  bool writing_ = false;
  bool overflow_queued_ = false;
  bool congested_ = false;
  asio::steady_timer stuck_timer_;
  std::uint64_t stuck_generation_ = 0;
  std::int64_t last_progress_ns_ = 0;  // congested: when the client last took bytes
  std::uint64_t progress_sent_ = 0;    // bytes_ at the last stuck check
  long progress_unread_ = -1;          // unread_by_peer() at the last stuck check
  asio::steady_timer drain_timer_;

  // Watch.
  proto::WatchRequest watch_;
  bool watching_ = false;                                         // a watch request has been made
  std::unordered_map<std::string, std::uint32_t> sample_counts_;  // for sample_decimation, per stream
  std::map<std::string, bool> pending_calibrations_;              // stream → ofi, asked by this client

  // Counters (STATS, OVERFLOW).
  std::uint64_t requests_ = 0;
  std::uint64_t errors_ = 0;
  std::uint64_t messages_ = 0;
  std::uint64_t bytes_ = 0;
  std::uint64_t dropped_samples_ = 0;
  std::uint64_t dropped_other_ = 0;
  std::uint64_t overflow_samples_ = 0;  // since the last OVERFLOW sent
  std::uint64_t overflow_other_ = 0;
  std::optional<std::int64_t> pid_;
};

}  // namespace gaitd::daemon
