#pragma once
// The active half of a driver: the handshake state machine that talks to a real device through a
// Transport, with time from an injected Clock. Everything it reads and writes goes through its
// Session, so what the Session saw is exactly what a capture of the link holds.
#include <atomic>

#include "core/clock.hpp"
#include "core/expected.hpp"
#include "drivers/device_config.hpp"
#include "drivers/session.hpp"
#include "drivers/transport/transport.hpp"

namespace gaitd::drivers {

class Driver {
 public:
  virtual ~Driver() = default;
  // Identify the device, configure it as DeviceConfig says and start streaming. Bounded in time;
  // on failure the message names the port (Transport::describe) and what was expected.
  virtual Expected<void> start(Transport& transport) = 0;
  // Read and decode until `stop` is set (returns ok) or the link fails (returns its error;
  // Errc::kClosed when the device vanished, Errc::kTimeout when it went silent).
  virtual Expected<void> stream(Transport& transport, const std::atomic<bool>& stop) = 0;
  // Best effort: leave the device idle (GoToConfig / STOP_STREAMING). Never blocks long.
  virtual void halt(Transport& transport) = 0;
  virtual Session& session() = 0;
};

}  // namespace gaitd::drivers
