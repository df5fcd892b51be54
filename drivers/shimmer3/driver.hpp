#pragma once
// The Shimmer3 driver (drivers/driver.hpp): the connect sequence of docs/reference/shimmer3.md §6
// over any Transport, with time from the injected Clock, through the shared DeviceLink
// (drivers/common/link.hpp): every byte read goes to the session and every command is passed to it
// before it is written, so a capture of the link replays alike.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/clock.hpp"
#include "drivers/common/link.hpp"
#include "drivers/driver.hpp"
#include "drivers/shimmer3/session.hpp"

namespace gaitd::drivers::shimmer3 {

// The log component of the family (DriverFactory::logger, [log] components).
inline constexpr std::string_view kLogComponent = "shimmer3";

// The family's [[device]] key: the wide-range accelerometer's full scale, g (2, 4, 8, 16; default 8).
inline constexpr std::string_view kKeyWrRange = "wr_range_g";
inline double configured_wr_range_g(const DeviceConfig& config) {
  return family_value(config, std::string(kKeyWrRange), 8.0);
}

// Bounded waits (JAVA ShimmerBluetooth: 5 s per command when idle, 2 s while streaming; §6).
struct DriverTiming {
  std::int64_t command_timeout_ns = 5'000'000'000;
  std::int64_t dummy_timeout_ns = 1'000'000'000;  // the first command after connect may be lost
  std::int64_t quiet_ns = 50'000'000;             // drain after the dummy read
  std::int64_t silence_ns = 2'000'000'000;        // stream(): no data packet for this long
  std::int64_t stop_drain_ns = 400'000'000;       // JAVA waits 400 ms after STOP_STREAMING
  std::int64_t read_slice_ns = 50'000'000;        // DeviceLink's slice: how often a wait looks at its flag
  int attempts = 2;                               // per command
};

// What the driver asks of the device, from DeviceConfig (validated in start()).
struct DriverPlan {
  double rate_hz = 512.0;
  std::uint16_t ticks = 64;
  bool ln_accel = true;
  bool wr_accel = true;
  bool mag = true;
  bool gyro = false;
  double wr_range_g = 8.0;
};
// Fills `plan`, or says which key (rate_hz, sensors, wr_range_g) makes the configuration unusable.
std::optional<ConfigProblem> plan_from_config(const DeviceConfig& config, DriverPlan& plan);

class Shimmer3Driver final : public Driver {
 public:
  // `sink` and `clock` are kept and must outlive the driver.
  Shimmer3Driver(const DeviceConfig& config, SessionSink& sink, const core::Clock& clock, DriverTiming timing = {});

  Expected<void> start(Transport& transport) override;
  Expected<void> stream(Transport& transport, const std::atomic<bool>& stop) override;
  void halt(Transport& transport) override;
  Session& session() override { return session_; }
  Shimmer3Session& shimmer_session() { return session_; }

 private:
  enum class Outcome : std::uint8_t { kDone, kNacked, kTimedOut };
  // Sends one command and waits for its ack / response. Errors only for a failed link.
  Expected<Outcome> command(Transport& transport, const std::vector<std::uint8_t>& bytes, int attempts);
  // Sends a command that must succeed; the error names the port and what was expected.
  Expected<void> require(Transport& transport, const std::vector<std::uint8_t>& bytes, const char* why);
  Expected<void> write(Transport& transport, const std::vector<std::uint8_t>& bytes);
  void halt_and_drain(Transport& transport);
  Error link_error(const Error& error, const std::string& doing) const;
  std::string where() const { return "shimmer3 on " + port_; }

  DeviceConfig config_;
  const core::Clock& clock_;
  DriverTiming timing_;
  Shimmer3Session session_;
  DeviceLink link_;
  std::string port_;
};

}  // namespace gaitd::drivers::shimmer3
