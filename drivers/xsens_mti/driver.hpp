#pragma once
// XsensDriver: the handshake state machine (drivers/driver.hpp) over any Transport — a tty (FTDI
// converter, the kernel's xsens_mt ttyUSB, a pty) or the libusb bulk transport. It never parses
// bytes itself: everything read goes through its XsensSession, which reports frames back.
//
// start(): baud detection (when DeviceConfig::baud = 0) → GoToConfig with retries while the device
// may still be streaming (and Reset if it keeps ignoring it, xbus.md §5 field report) → ReqDID,
// ReqProductCode, ReqFWRev, ReqHardwareVersion, ReqConfiguration → output configuration (MTData2:
// SetOutputConfiguration; legacy: SetOutputMode / SetOutputSettings / SetPeriod) → GoToMeasurement.
// Every wait is bounded by the injected clock; failures name the port and what was expected.
#include <array>
#include <atomic>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/clock.hpp"
#include "drivers/common/link.hpp"
#include "drivers/driver.hpp"
#include "drivers/xsens_mti/session.hpp"

namespace gaitd::drivers::xsens {

// The log component of the family (DriverFactory::logger, [log] components).
inline constexpr std::string_view kLogComponent = "xsens";

// The family's [[device]] key: which generation's messages to configure ("auto", "mtdata2", "legacy").
inline constexpr std::string_view kKeyOutput = "output";
inline std::string configured_output(const DeviceConfig& config) {
  return family_value(config, std::string(kKeyOutput), std::string("auto"));
}

// Bounds of every wait (defaults follow xbus.md §2/§5; tests may shorten them).
struct DriverTiming {
  std::int64_t read_chunk_ns = 50'000'000;          // longest single read (DeviceLink's slice)
  std::int64_t baud_probe_ns = 350'000'000;         // per candidate baud rate
  std::int64_t goto_config_retry_ns = 100'000'000;  // GoToConfig every 100 ms (field report)
  std::int64_t goto_config_budget_ns = 1'500'000'000;
  std::int64_t after_reset_budget_ns = 3'000'000'000;  // field report: acked ≈ 1.7 s after Reset
  std::int64_t reply_timeout_ns = 500'000'000;
  int request_attempts = 3;
  std::int64_t min_silence_ns = 1'000'000'000;  // stream(): no sample for this long → kTimeout
};

// Baud rates tried when DeviceConfig::baud = 0 (xbus.md §5, ETHZ find_baudrate order).
inline constexpr std::array<std::uint32_t, 8> kBaudCandidates = {115200, 460800, 921600, 230400,
                                                                 57600,  38400,  19200,  9600};

class XsensDriver final : public Driver, private FrameObserver {
 public:
  // `sink` and `clock` are kept and must outlive the driver.
  XsensDriver(const DeviceConfig& config, SessionSink& sink, const core::Clock& clock, DriverTiming timing = {});
  ~XsensDriver() override;

  Expected<void> start(Transport& transport) override;
  Expected<void> stream(Transport& transport, const std::atomic<bool>& stop) override;
  void halt(Transport& transport) override;
  Session& session() override { return session_; }
  XsensSession& xsens_session() { return session_; }

  // What start() found (valid after it succeeded).
  std::uint32_t baud() const { return baud_; }
  bool used_reset() const { return used_reset_; }

 private:
  struct Awaited {
    std::uint8_t mid = 0;
    bool got = false;
    bool error = false;
    std::vector<std::uint8_t> payload;
  };

  void on_frame(const Frame& frame) override;
  Error fail(Errc code, const std::string& what) const;
  Expected<void> send(Transport& transport, std::uint8_t mid, std::span<const std::uint8_t> payload = {});
  // Reads and decodes until `awaited_.got` (or `awaited_.error`) or the deadline. True if it came.
  Expected<bool> pump(Transport& transport, std::int64_t deadline_ns);
  // Sends a request and waits for `reply` (retrying); fails on Error, timeout or link loss.
  Expected<std::vector<std::uint8_t>> request(Transport& transport, std::uint8_t mid,
                                              std::span<const std::uint8_t> payload, std::uint8_t reply);
  Expected<void> detect_baud(Transport& transport);
  Expected<void> go_to_config(Transport& transport);
  Expected<void> configure_mtdata2(Transport& transport, bool& unsupported);
  Expected<void> configure_legacy(Transport& transport);
  std::string received_summary() const;

  DeviceConfig config_;
  const core::Clock& clock_;
  DriverTiming timing_;
  XsensSession session_;
  DeviceLink link_;
  std::string port_;
  Awaited awaited_;
  bool wakeup_seen_ = false;
  bool answer_wakeup_ = false;
  std::uint32_t baud_ = 0;
  bool in_config_ = false;
  bool used_reset_ = false;
  bool want_gyro_ = true;
  bool want_mag_ = true;
};

// The factory's check_config: output, sensors and a rate the configured output can run at.
std::optional<ConfigProblem> check_config(const DeviceConfig& config);

// DeviceConfig → driver (the factory's make_driver).
std::unique_ptr<Driver> make_driver(const DeviceConfig& config, SessionSink& sink, const core::Clock& clock);

}  // namespace gaitd::drivers::xsens
