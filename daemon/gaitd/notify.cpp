#include "daemon/gaitd/notify.hpp"

#include <cstdint>
#include <cstdlib>
#include <systemd/sd-daemon.h>

#include "daemon/gaitd/logging.hpp"

namespace gaitd::daemon {

Notifier Notifier::from_environment() {
  Notifier n;
  const char* socket = std::getenv("NOTIFY_SOCKET");
  n.active_ = socket != nullptr && *socket != '\0';
  std::uint64_t usec = 0;
  if (n.active_ && sd_watchdog_enabled(0, &usec) > 0 && usec > 0)
    n.watchdog_period_ = std::chrono::microseconds(usec / 2);
  return n;
}

void Notifier::send(const std::string& message) {
  if (!active_) return;
  const int r = sd_notify(0, message.c_str());
  if (r < 0) component_logger("daemon")->warn("sd_notify failed: {}", -r);
}

void Notifier::ready(std::string_view status) {
  last_status_ = status;
  send("READY=1\nSTATUS=" + last_status_);
}

void Notifier::status(std::string_view status) {
  if (status == last_status_) return;
  last_status_ = status;
  send("STATUS=" + last_status_);
}

void Notifier::stopping() {
  send("STOPPING=1\nSTATUS=stopping");
}

void Notifier::watchdog() {
  send("WATCHDOG=1");
}

}  // namespace gaitd::daemon
