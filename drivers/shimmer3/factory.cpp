// The Shimmer3 entry of the driver registry (drivers/registry.cpp lists it).
#include <array>
#include <cstdio>
#include <memory>

#include "drivers/registry.hpp"
#include "drivers/shimmer3/driver.hpp"
#include "drivers/shimmer3/emulator.hpp"
#include "drivers/shimmer3/hints.hpp"
#include "drivers/shimmer3/sdlog.hpp"
#include "drivers/shimmer3/session.hpp"

namespace gaitd::drivers {

namespace {

std::unique_ptr<Session> make_shimmer3_session(SessionSink& sink, const SessionOptions& options) {
  return std::make_unique<shimmer3::Shimmer3Session>(sink, options);
}

std::unique_ptr<Driver> make_shimmer3_driver(const DeviceConfig& config, SessionSink& sink, const core::Clock& clock) {
  return std::make_unique<shimmer3::Shimmer3Driver>(config, sink, clock);
}

Expected<std::unique_ptr<Emulator>> make_shimmer3_emulator(const EmulatorConfig& config) {
  Expected<std::unique_ptr<shimmer3::Shimmer3Emulator>> emulator = shimmer3::Shimmer3Emulator::create(config);
  if (!emulator) return emulator.error();
  return std::unique_ptr<Emulator>(std::move(*emulator));
}

std::optional<ConfigProblem> check_shimmer3_config(const DeviceConfig& config) {
  shimmer3::DriverPlan plan;
  return shimmer3::plan_from_config(config, plan);
}

// wr_range_g: the wide-range accelerometer's full scale, one of the LSM303 ranges (shimmer3.md).
std::optional<std::string> store_wr_range(DeviceConfig& config, const ConfigValue& value) {
  double g = 0.0;
  if (const auto* i = std::get_if<std::int64_t>(&value))
    g = static_cast<double>(*i);
  else if (const auto* f = std::get_if<double>(&value))
    g = *f;
  else
    return std::string("must be a number (got ") + config_value_type(value) + ")";
  if (g != 2.0 && g != 4.0 && g != 8.0 && g != 16.0) {
    char got[32];
    std::snprintf(got, sizeof got, "%g", g);
    return std::string("must be 2, 4, 8 or 16 (got ") + got + ")";
  }
  config.family[std::string(shimmer3::kKeyWrRange)] = g;
  return std::nullopt;
}

constexpr std::array<FamilyKey, 1> kKeys = {{{shimmer3::kKeyWrRange, &store_wr_range}}};

// No USB device is claimed. A Shimmer3 streams over Bluetooth SPP (/dev/rfcommN, which is not
// USB). Its dock is an FTDI FT2232-style adapter (two ttys: bootloader and device) whose UART
// speaks the '$'-framed dock protocol, not the streaming protocol (shimmer3.md §6.1), and the
// FTDI VID:PID (0403:6010 / 0403:6001) is shared by countless unrelated adapters: claiming it
// would make auto-detection open other people's devices.
constexpr std::span<const UsbClaim> kNoUsb;

// shimmer3-sd: the SD-card files of LogAndStream / SDLog, read offline (sdlog.hpp). There is no
// device to talk to: the entry is not live, so the configuration refuses the name, and what would
// run it live fails at once and says why.
std::unique_ptr<Session> make_sd_session(SessionSink& sink, const SessionOptions& options) {
  return std::make_unique<shimmer3::Shimmer3SdSession>(sink, options);
}

constexpr const char* kSdOffline =
    "shimmer3-sd reads Shimmer3 SD-card files offline (gaitctl analyze FILE --driver shimmer3-sd); a live "
    "Shimmer3 is driver \"shimmer3\"";

class SdFileOnly final : public Driver {
 public:
  SdFileOnly(SessionSink& sink, const SessionOptions& options) : session_(sink, options) {}
  Expected<void> start(Transport&) override {
    return make_error(Errc::kUnsupported, std::string("driver: ") + kSdOffline);
  }
  Expected<void> stream(Transport&, const std::atomic<bool>&) override {
    return make_error(Errc::kUnsupported, std::string("driver: ") + kSdOffline);
  }
  void halt(Transport&) override {}
  Session& session() override { return session_; }

 private:
  shimmer3::Shimmer3SdSession session_;
};

std::unique_ptr<Driver> make_sd_driver(const DeviceConfig& /*config*/, SessionSink& sink, const core::Clock&) {
  return std::make_unique<SdFileOnly>(sink, SessionOptions{});
}

Expected<std::unique_ptr<Emulator>> make_sd_emulator(const EmulatorConfig&) {
  return make_error(Errc::kUnsupported, "shimmer3-sd has no emulator (it reads files)");
}

std::optional<ConfigProblem> check_sd_config(const DeviceConfig&) {
  return ConfigProblem{"driver", kSdOffline};
}

// A raw Bluetooth stream lacks the inquiry (its layout) and may need the IMU generation and
// timestamp width; an SD file's header holds the layout and timestamps, not always the IMU.
constexpr DecodeOption kInquiryOption{shimmer3::kHintInquiry,
                                      "the inquiry response as the device sent it (hex, FF ack optional)",
                                      &shimmer3::check_inquiry_text};
constexpr DecodeOption kImuOption{shimmer3::kHintImu,
                                  "IMU generation: lsm303dlhc | lsm303ahtr (default lsm303dlhc; SD files: from the header)",
                                  &shimmer3::check_imu_text};
constexpr DecodeOption kTimestampOption{shimmer3::kHintTimestampBytes, "timestamp width: 2 or 3 (default from the stream)",
                                        &shimmer3::check_timestamp_bytes_text};
constexpr std::array<DecodeOption, 3> kStreamOptions = {kInquiryOption, kImuOption, kTimestampOption};
constexpr std::array<DecodeOption, 1> kSdOptions = {kImuOption};

}  // namespace

extern const DriverFactory kShimmer3SdFactory;
const DriverFactory kShimmer3SdFactory = {
    .name = "shimmer3-sd",
    .logger = shimmer3::kLogComponent,
    .live = false,
    .make_session = &make_sd_session,
    .make_driver = &make_sd_driver,
    .make_emulator = &make_sd_emulator,
    .keys = {},
    .decode_options = kSdOptions,
    .check_config = &check_sd_config,
    .usb = kNoUsb,
    .probes_bluetooth = false,
};

extern const DriverFactory kShimmer3Factory;
const DriverFactory kShimmer3Factory = {
    .name = "shimmer3",
    .logger = shimmer3::kLogComponent,
    .live = true,
    .make_session = &make_shimmer3_session,
    .make_driver = &make_shimmer3_driver,
    .make_emulator = &make_shimmer3_emulator,
    .keys = kKeys,
    .decode_options = kStreamOptions,
    .check_config = &check_shimmer3_config,
    .usb = kNoUsb,
    .probes_bluetooth = true,
};

}  // namespace gaitd::drivers
