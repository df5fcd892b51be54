#pragma once
// The MQTT bridge (docs/MQTT.md): a server-side subscriber, like a socket client, that publishes the
// objects the server fans out to a broker — the same encoded JSON lines, one topic per stream and
// class — and, when asked to, takes mark/record/calibrate requests from a command topic.
//
// Threads: offer(), fill_stats(), start() and stop() run on the server thread, which never waits
// for the broker: objects go into a queue bounded at mqtt.queue_bytes (SAMPLE dropped first,
// DISTANCE last, every drop counted) and are handed to libmosquitto only while a session is up and
// fewer than kWindow are unacknowledged, so libmosquitto's own (unbounded) queue stays small. The
// network thread is the bridge's own: it runs mosquitto_loop() (socket I/O, keep-alive, QoS 1
// retries after a reconnect) and the reconnect back-off, and hands what it learns (connected,
// refused, lost, acknowledged, a command) back to the server thread through asio::post.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "core/expected.hpp"
#include "daemon/config/config.hpp"
#include "daemon/gaitd/asio.hpp"
#include "daemon/gaitd/server.hpp"

struct mosquitto;
struct mosquitto_message;

namespace gaitd::daemon {

class MqttBridge final : public ServerExtension {
 public:
  // Messages handed to libmosquitto and not yet acknowledged, at most.
  static constexpr std::size_t kWindow = 64;
  // Command messages waiting for the server thread, at most; more are dropped and counted.
  static constexpr std::size_t kMaxPendingCommands = 16;
  // Objects are handed to libmosquitto in batches this long after the first of them.
  static constexpr std::chrono::milliseconds kPumpDelay{5};

  // `io` runs the server thread; `server` answers the command topic's requests. Both outlive the
  // bridge. `hostname` fills the default client id and topic prefix.
  MqttBridge(asio::io_context& io, Server& server, const MqttConfig& config, const std::string& hostname);
  ~MqttBridge() override;
  MqttBridge(const MqttBridge&) = delete;
  MqttBridge& operator=(const MqttBridge&) = delete;

  // Reads the password file, sets up TLS and the last will, starts the network thread and the
  // first connection attempt. A broker that is down is retried, not an error; a password file or
  // certificate that cannot be used is (the message names the key).
  Expected<void> start();
  // Publishes the status "offline", lets the queue drain for at most `flush_s`, disconnects,
  // joins the network thread and calls `done` (server thread).
  void stop(double flush_s, std::function<void()> done);

  proto::ClassSet tapped_classes() const override { return config_.classes; }
  void offer(const Event& event, const std::shared_ptr<const std::string>& line) override;
  void fill_stats(proto::StatsState& stats) const override;

  const std::string& topic_prefix() const { return prefix_; }
  // "<prefix>/<stream>/<class>" and friends (docs/MQTT.md "Topics"), for tests and the log.
  std::string topic_for(const Event& event) const;

 private:
  enum class Priority : std::uint8_t { kSample, kOther, kDistance };
  struct Pending {
    std::shared_ptr<const std::string> line;  // '\n' included (not published)
    std::string topic;
    proto::ServerClass cls;
    std::uint8_t qos;
    bool retain;
    std::size_t bytes;
  };
  struct Outstanding {
    proto::ServerClass cls;
    std::uint8_t qos;
    std::size_t bytes;
  };
  // What the network thread tells the server thread.
  struct NetworkEvent {
    enum class Kind : std::uint8_t { kConnected, kRefused, kLost, kPublished, kCommand, kCommandTooLong };
    Kind kind;
    int code = 0;  // CONNACK code (kRefused), mosquitto error (kLost), message id (kPublished)
    std::string payload;
  };

  static void on_connect(mosquitto* mosq, void* self, int rc);
  static void on_disconnect(mosquitto* mosq, void* self, int rc);
  static void on_publish(mosquitto* mosq, void* self, int mid);
  static void on_message(mosquitto* mosq, void* self, const mosquitto_message* message);
  void network_loop();
  void tell(NetworkEvent event);  // network thread → server thread

  void drain_network_events();  // server thread
  void handle(NetworkEvent& event);
  void enqueue(std::shared_ptr<const std::string> line, std::string topic, proto::ServerClass cls, bool retain);
  bool make_room(std::size_t bytes, Priority priority);
  void count_drop(proto::ServerClass cls, std::uint64_t n);
  void pump();
  void command(const std::string& payload);
  void reply(std::string line);
  void check_flushed();

  asio::io_context& io_;
  Server& server_;
  const MqttConfig config_;
  std::string client_id_;
  std::string prefix_;
  std::string status_topic_;
  std::string command_topic_;
  std::string reply_topic_;
  mosquitto* mosq_ = nullptr;

  // Server thread.
  std::deque<Pending> pending_;
  std::size_t pending_bytes_ = 0;
  std::unordered_map<int, Outstanding> outstanding_;
  std::size_t outstanding_bytes_ = 0;
  bool connected_ = false;
  bool pump_posted_ = false;
  asio::steady_timer pump_timer_;
  bool ever_connected_ = false;
  int last_problem_ = 0;  // the last refusal/loss code logged, so a retry that fails alike is a debug line
  std::chrono::steady_clock::time_point last_drop_log_{};
  proto::MqttCounters counters_;
  bool stopping_ = false;
  std::function<void()> stop_done_;
  std::chrono::steady_clock::time_point stop_deadline_{};
  std::unique_ptr<asio::steady_timer> stop_timer_;

  // Network thread ↔ server thread.
  std::mutex mutex_;
  std::vector<NetworkEvent> inbox_;     // guarded by mutex_
  std::size_t inbox_commands_ = 0;      // guarded by mutex_
  std::uint64_t commands_dropped_ = 0;  // guarded by mutex_
  bool drain_posted_ = false;           // guarded by mutex_
  std::condition_variable wake_;
  std::atomic<bool> quit_{false};
  std::atomic<bool> socket_up_{false};  // network thread: a session was accepted in this round
  std::atomic<bool> refused_{false};    // network thread: the broker refused it in this round
  std::thread thread_;
};

}  // namespace gaitd::daemon
