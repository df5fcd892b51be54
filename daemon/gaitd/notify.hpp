#pragma once
// The systemd service-manager protocol (sd_notify(3)): READY=1 once the socket listens, STATUS=
// lines, WATCHDOG=1 pings and STOPPING=1. Without $NOTIFY_SOCKET every call is a no-op, so the
// same binary runs by hand.
#include <chrono>
#include <optional>
#include <string>
#include <string_view>

namespace gaitd::daemon {

class Notifier {
 public:
  // Reads $NOTIFY_SOCKET and $WATCHDOG_USEC/$WATCHDOG_PID (sd_watchdog_enabled).
  static Notifier from_environment();

  bool active() const { return active_; }
  void ready(std::string_view status);
  // Sends STATUS= only when it changed, so a periodic caller does not flood the manager.
  void status(std::string_view status);
  void stopping();
  void watchdog();
  // Half of WATCHDOG_USEC (sd_watchdog_enabled(3) recommends pinging at half the timeout).
  std::optional<std::chrono::microseconds> watchdog_period() const { return watchdog_period_; }

 private:
  void send(const std::string& message);
  bool active_ = false;
  std::optional<std::chrono::microseconds> watchdog_period_;
  std::string last_status_;
};

}  // namespace gaitd::daemon
