#pragma once
// The service: configuration in, server and backend wired, systemd told (READY, STATUS, WATCHDOG,
// STOPPING), signals handled. One Asio thread — the caller of run() — carries the server, the
// watchdog and the status updates, so a stalled server thread stops the watchdog pings.
#include <memory>
#include <optional>
#include <string>

#include "daemon/config/config.hpp"
#include "daemon/gaitd/asio.hpp"
#include "daemon/gaitd/backend.hpp"
#include "daemon/gaitd/cli_options.hpp"
#include "daemon/gaitd/http_server.hpp"
#include "daemon/gaitd/mqtt_bridge.hpp"
#include "daemon/gaitd/notify.hpp"
#include "daemon/gaitd/server.hpp"

namespace gaitd::daemon {

class App {
 public:
  // `backend` may be null: the server then answers VERSION, ping, stats and an empty device list.
  App(DaemonConfig config, RunOptions options, std::unique_ptr<Backend> backend);
  ~App();
  App(const App&) = delete;
  App& operator=(const App&) = delete;

  // Opens the socket, starts the backend, notifies READY and serves until SIGTERM/SIGINT or
  // request_stop(). Returns the exit code: 0 after a clean stop, 1 when start-up failed.
  int run();
  // Thread-safe: begins the same graceful stop as SIGTERM.
  void request_stop();

  const std::string& socket_path() const { return socket_path_; }
  // Any thread, after run() started (tests).
  const Server& server() const { return *server_; }

 private:
  void shutdown(const char* why);
  void schedule_watchdog();
  void schedule_status();
  std::string status_line() const;

  DaemonConfig config_;
  RunOptions options_;
  std::string socket_path_;
  asio::io_context io_;
  std::unique_ptr<Backend> backend_;
  std::unique_ptr<Server> server_;
  std::unique_ptr<MqttBridge> mqtt_;  // [mqtt] broker set
  std::unique_ptr<HttpServer> http_;  // [http] listen set, or --simulate
  bool http_implicit_ = false;        // from --simulate: a busy port is a warning, not a failure
  Notifier notifier_;
  asio::signal_set signals_;
  asio::steady_timer watchdog_timer_;
  asio::steady_timer status_timer_;
  bool stopping_ = false;
};

// The whole of gaitd's main(): parse, load, check, log, run. Returns the exit code
// (0 ok, 1 runtime failure, 2 usage/config error, 3 unreadable input).
int gaitd_main(int argc, const char* const* argv);

}  // namespace gaitd::daemon
