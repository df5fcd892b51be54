#include "drivers/xsens_mti/driver.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <spdlog/spdlog.h>

#include "drivers/common/log.hpp"
#include "drivers/common/time.hpp"
#include "drivers/xsens_mti/mtdata.hpp"
#include "drivers/xsens_mti/mtdata2.hpp"
#include "drivers/xsens_mti/xbus.hpp"

namespace gaitd::drivers::xsens {

namespace {

std::shared_ptr<spdlog::logger> logger() { return component_logger(kLogComponent); }

std::string hex_mid(std::uint8_t m) {
  char text[48];
  const char* name = message_name(m);
  std::snprintf(text, sizeof text, "%s (0x%02X)", name ? name : "message", m);
  return text;
}

bool is_link_error(const Error& e) {
  return e.code == Errc::kClosed || e.code == Errc::kIo;
}

}  // namespace

XsensDriver::XsensDriver(const DeviceConfig& config, SessionSink& sink, const core::Clock& clock, DriverTiming timing)
    : config_(config),
      clock_(clock),
      timing_(timing),
      session_(sink, SessionOptions{}),
      link_(session_, clock, timing.read_chunk_ns) {
  session_.set_observer(this);
}

XsensDriver::~XsensDriver() {
  session_.set_observer(nullptr);
}

void XsensDriver::on_frame(const Frame& frame) {
  if (frame.mid == mid::kWakeUp) wakeup_seen_ = true;
  if (awaited_.mid != 0 && frame.mid == awaited_.mid && !awaited_.got) {
    awaited_.got = true;
    awaited_.payload.assign(frame.payload.begin(), frame.payload.end());
  } else if (awaited_.mid != 0 && frame.mid == mid::kError && !awaited_.got) {
    awaited_.error = true;
    awaited_.payload.assign(frame.payload.begin(), frame.payload.end());
  }
}

Error XsensDriver::fail(Errc code, const std::string& what) const {
  return make_error(code, "xsens-mti on " + port_ + ": " + what);
}

std::string XsensDriver::received_summary() const {
  const DecodeStats& s = session_.stats();
  char text[160];
  std::snprintf(text, sizeof text, " (received %llu bytes: %llu valid frames, %llu bytes rejected)",
                static_cast<unsigned long long>(s.bytes), static_cast<unsigned long long>(s.frames),
                static_cast<unsigned long long>(s.rejected_bytes));
  return text;
}

Expected<void> XsensDriver::send(Transport& transport, std::uint8_t m, std::span<const std::uint8_t> payload) {
  const std::vector<std::uint8_t> frame = make_frame(m, payload);
  auto written = link_.send(transport, frame);
  if (!written) return fail(written.error().code, "cannot send " + hex_mid(m) + ": " + written.error().message);
  return {};
}

Expected<bool> XsensDriver::pump(Transport& transport, std::int64_t deadline_ns) {
  for (;;) {
    if (wakeup_seen_) {
      wakeup_seen_ = false;
      // WakeUpAck within 500 ms keeps a freshly powered device in Config (xbus.md §2).
      if (answer_wakeup_)
        if (auto sent = send(transport, mid::kWakeUpAck); !sent) return sent.error();
    }
    if (awaited_.got || awaited_.error) return true;
    auto came = link_.pump(transport, deadline_ns - clock_.now_ns(),
                           [&] { return wakeup_seen_ || awaited_.got || awaited_.error; });
    if (!came) return fail(came.error().code, "link lost: " + came.error().message);
    if (!*came) return false;
  }
}

Expected<std::vector<std::uint8_t>> XsensDriver::request(Transport& transport, std::uint8_t m,
                                                         std::span<const std::uint8_t> payload, std::uint8_t reply) {
  for (int attempt = 0; attempt < timing_.request_attempts; ++attempt) {
    awaited_ = Awaited{reply, false, false, {}};
    if (auto sent = send(transport, m, payload); !sent) return sent.error();
    auto came = pump(transport, clock_.now_ns() + timing_.reply_timeout_ns);
    if (!came) return came.error();
    if (awaited_.got) {
      awaited_.mid = 0;
      return std::move(awaited_.payload);
    }
    if (awaited_.error) {
      awaited_.mid = 0;
      return fail(Errc::kProtocol, hex_mid(m) + " answered " + describe_error(awaited_.payload));
    }
  }
  awaited_.mid = 0;
  char what[64];
  std::snprintf(what, sizeof what, " in %d attempts of ", timing_.request_attempts);
  return fail(Errc::kTimeout, "no " + hex_mid(reply) + " after " + hex_mid(m) + what +
                                  format_seconds(timing_.reply_timeout_ns) + received_summary());
}

Expected<void> XsensDriver::detect_baud(Transport& transport) {
  if (config_.baud != 0) {
    if (auto set = transport.set_baud(config_.baud); !set)
      return fail(set.error().code, "cannot set " + std::to_string(config_.baud) + " baud: " + set.error().message);
    baud_ = config_.baud;
    return {};
  }
  // xbus.md §5: the host should try several rates. A rate is right once the device answers
  // GoToConfig or at least two valid frames (a streaming device that ignores GoToConfig) arrive.
  std::string tried;
  for (std::uint32_t baud : kBaudCandidates) {
    if (auto set = transport.set_baud(baud); !set)
      return fail(set.error().code, "cannot set " + std::to_string(baud) + " baud: " + set.error().message);
    transport.flush_input();
    const std::uint64_t frames_before = session_.stats().frames;
    const std::int64_t deadline = clock_.now_ns() + timing_.baud_probe_ns;
    awaited_ = Awaited{mid::kGoToConfigAck, false, false, {}};
    while (clock_.now_ns() < deadline) {
      if (auto sent = send(transport, mid::kGoToConfig); !sent) return sent.error();
      auto came = pump(transport, std::min(deadline, clock_.now_ns() + timing_.goto_config_retry_ns));
      if (!came) return came.error();
      if (awaited_.got || session_.stats().frames >= frames_before + 2) {
        in_config_ = awaited_.got;
        awaited_.mid = 0;
        baud_ = baud;
        return {};
      }
      awaited_.error = false;
    }
    tried += (tried.empty() ? "" : ", ") + std::to_string(baud);
  }
  awaited_.mid = 0;
  return fail(Errc::kTimeout, "no valid Xbus frame at " + tried + " baud (" + format_seconds(timing_.baud_probe_ns) +
                                  " each)" + received_summary());
}

Expected<void> XsensDriver::go_to_config(Transport& transport) {
  if (in_config_) return {};
  // GoToConfig every 100 ms while reading on: a streaming device queues the ack behind its data.
  // Some devices ignore it until a Reset; after the Reset it is acked about 1.7 s later (xbus.md §5).
  for (int phase = 0; phase < 2; ++phase) {
    if (phase == 1) {
      used_reset_ = true;
      logger()->warn("xsens-mti on {}: no GoToConfigAck within {}; sending Reset (xbus.md §5)", port_,
                     format_seconds(timing_.goto_config_budget_ns));
      if (auto sent = send(transport, mid::kReset); !sent) return sent.error();
    }
    const std::int64_t deadline =
        clock_.now_ns() + (phase == 0 ? timing_.goto_config_budget_ns : timing_.after_reset_budget_ns);
    awaited_ = Awaited{mid::kGoToConfigAck, false, false, {}};
    while (clock_.now_ns() < deadline) {
      if (auto sent = send(transport, mid::kGoToConfig); !sent) return sent.error();
      auto came = pump(transport, std::min(deadline, clock_.now_ns() + timing_.goto_config_retry_ns));
      if (!came) {
        if (phase == 1 && came.error().code == Errc::kClosed) {
          return fail(Errc::kClosed,
                      "the device vanished after Reset (a native-USB MTi re-enumerates, xbus.md §5): reconnect");
        }
        return came.error();
      }
      if (awaited_.got) {
        awaited_.mid = 0;
        in_config_ = true;
        return {};
      }
      awaited_.error = false;  // an Error to GoToConfig is not an answer: keep trying
    }
  }
  awaited_.mid = 0;
  return fail(Errc::kTimeout, "no GoToConfigAck (0x31) to GoToConfig every " + format_seconds(timing_.goto_config_retry_ns) +
                                  " for " + format_seconds(timing_.goto_config_budget_ns) + ", nor for " +
                                  format_seconds(timing_.after_reset_budget_ns) + " after Reset" + received_summary());
}

namespace {
std::string format_hz(double hz) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g Hz", hz);
  return buffer;
}
constexpr const char* kMtdata2Rates =
    "rates that divide 400 Hz (1, 2, 4, 5, 8, 10, 16, 20, 25, 40, 50, 80, 100, 200, 400)";

// The generation an emulate: port answers as: its model= option (XsensEmulator: mti-legacy speaks
// legacy MTData, mti-100 — the default — MTData2); "" for a real port, which only the device can tell.
std::string emulated_output(const std::string& port) {
  if (port.rfind("emulate:", 0) != 0) return "";
  std::size_t at = port.find(",model=");
  if (at == std::string::npos) return "mtdata2";
  at += 7;
  return port.substr(at, port.find(',', at) - at) == "mti-legacy" ? "legacy" : "mtdata2";
}

// What the configured output can run at. The driver checks this at every start; the factory's
// check_config (at load) also knows the generation of an emulated port.
std::optional<ConfigProblem> settings_problem(const DeviceConfig& config, const std::string& output) {
  if (output != "auto" && output != "mtdata2" && output != "legacy")
    return ConfigProblem{std::string(kKeyOutput), "'" + output + "' (expected auto, mtdata2 or legacy)"};
  if (!(config.rate_hz >= 0.0) || !std::isfinite(config.rate_hz))
    return ConfigProblem{"rate_hz", "must be a positive number of Hz"};
  for (const std::string& s : config.sensors)
    if (s != "acc" && s != "gyr" && s != "gyro" && s != "mag")
      return ConfigProblem{"sensors", "unknown Xsens MTi sensor '" + s + "' (acc, gyr, mag)"};
  if (config.rate_hz == 0.0) return std::nullopt;  // the generation's default
  const std::string rate = format_hz(config.rate_hz);
  if (output == "mtdata2" && !mtdata2_rate(config.rate_hz))
    return ConfigProblem{"rate_hz", rate + ": MTData2 devices output at " + kMtdata2Rates};
  if (output == "legacy" && !legacy_rate(config.rate_hz))
    return ConfigProblem{"rate_hz", rate + ": the legacy MTi samples at 1.76–512 Hz"};
  if (!mtdata2_rate(config.rate_hz) && !legacy_rate(config.rate_hz))
    return ConfigProblem{"rate_hz",
                         rate + ": no MTi runs at it (MTData2: " + kMtdata2Rates + "; legacy MTData: 1.76–512 Hz)"};
  return std::nullopt;
}
}  // namespace

std::optional<ConfigProblem> check_config(const DeviceConfig& device) {
  // output = "auto" on an emulated port is known at load: a rate its model cannot run at is a
  // configuration error (exit 2, CONFIGURATION.md), not a device lost at run time.
  std::string output = configured_output(device);
  if (const std::string emulated = emulated_output(device.port); output == "auto" && !emulated.empty()) output = emulated;
  return settings_problem(device, output);
}

Expected<void> XsensDriver::configure_mtdata2(Transport& transport, bool& unsupported) {
  unsupported = false;
  const double rate = config_.rate_hz > 0.0 ? config_.rate_hz : 400.0;
  // output = "auto" on an MTData2 device: check_config allowed a rate only the legacy MTi has.
  if (!mtdata2_rate(rate))
    return fail(Errc::kInvalidArgument,
                "rate_hz = " + format_hz(rate) + ": MTData2 devices output at " + kMtdata2Rates);
  const double whole = std::round(rate);
  const auto hz = static_cast<std::uint16_t>(whole);
  std::vector<OutputEntry> entries = {
      {xdi::kPacketCounter, 0xFFFF}, {xdi::kSampleTimeFine, 0xFFFF}, {xdi::kAcceleration, hz}};
  if (want_gyro_) entries.push_back({xdi::kRateOfTurn, hz});
  // The magnetometer's maximum output rate is 100 Hz ([LLCP] Table 16).
  if (want_mag_) entries.push_back({xdi::kMagneticField, std::min<std::uint16_t>(hz, 100)});
  entries.push_back({xdi::kStatusWord, 0xFFFF});
  auto ack = request(transport, mid::kOutputConfiguration, serialize_output_configuration(entries),
                     mid::kOutputConfigurationAck);
  if (!ack) {
    unsupported = awaited_.error && !awaited_.payload.empty() && awaited_.payload[0] == 0x04;
    return ack.error();
  }
  if (auto applied = parse_output_configuration(*ack)) {
    for (const OutputEntry& e : *applied) {
      if ((e.xdi & xdi::kTypeMask) == xdi::kAcceleration && e.frequency != hz)
        logger()->warn("xsens-mti on {}: asked for {} Hz, the device applied {} Hz", port_, hz, e.frequency);
    }
  }
  return {};
}

Expected<void> XsensDriver::configure_legacy(Transport& transport) {
  const double rate = config_.rate_hz > 0.0 ? config_.rate_hz : 100.0;
  const double period = std::round(115200.0 / rate);  // units of 1/115200 s (xbus.md §2 SetPeriod)
  if (!legacy_rate(rate))
    return fail(Errc::kInvalidArgument, "rate_hz = " + format_hz(rate) + ": the legacy MTi samples at 1.76–512 Hz");
  if (std::abs(115200.0 / period - rate) > 1e-9 * rate) {
    logger()->warn("xsens-mti on {}: {} Hz is not a whole period; the device runs at {:.4f} Hz", port_, rate,
                   115200.0 / period);
  }
  std::vector<std::uint8_t> payload;
  put_u16(payload, output_mode::kCalibrated);
  if (auto r = request(transport, mid::kOutputMode, payload, mid::kOutputModeAck); !r) return r.error();
  std::uint32_t settings = output_settings::kTimestampSampleCounter;  // float32, NWU, acc/gyr/mag
  if (!want_gyro_) settings |= output_settings::kNoGyr;
  if (!want_mag_) settings |= output_settings::kNoMag;
  payload.clear();
  put_u32(payload, settings);
  if (auto r = request(transport, mid::kOutputSettings, payload, mid::kOutputSettingsAck); !r) return r.error();
  payload.clear();
  put_u16(payload, static_cast<std::uint16_t>(period));
  if (auto r = request(transport, mid::kPeriod, payload, mid::kPeriodAck); !r) return r.error();
  // Always: the rate is 115200/(period·(skip+1)), and a stored skip factor would divide it.
  payload.clear();
  put_u16(payload, 0);
  if (auto r = request(transport, mid::kOutputSkipFactor, payload, mid::kOutputSkipFactorAck); !r) return r.error();

  return {};
}

Expected<void> XsensDriver::start(Transport& transport) {
  port_ = transport.describe();
  in_config_ = false;
  used_reset_ = false;
  wakeup_seen_ = false;
  answer_wakeup_ = true;
  struct Done {
    bool& flag;
    ~Done() { flag = false; }
  } done{answer_wakeup_};

  if (auto problem = settings_problem(config_, configured_output(config_))) return fail(Errc::kInvalidArgument, problem->key + ": " + problem->why);
  if (!config_.sensors.empty()) {
    want_gyro_ = std::find(config_.sensors.begin(), config_.sensors.end(), "gyr") != config_.sensors.end() ||
                 std::find(config_.sensors.begin(), config_.sensors.end(), "gyro") != config_.sensors.end();
    want_mag_ = std::find(config_.sensors.begin(), config_.sensors.end(), "mag") != config_.sensors.end();
  }

  if (auto r = detect_baud(transport); !r) return r;
  if (auto r = go_to_config(transport); !r) return r;
  auto id = request(transport, mid::kReqDid, {}, mid::kDeviceId);
  if (!id) return id.error();
  // Product code, firmware, hardware version and Configuration are informative (the output is
  // configured explicitly below): a device that does not know a request (Error 0x04), or whose long
  // Configuration reply keeps arriving corrupted, is still usable.
  for (auto [req, rep] :
       {std::pair{mid::kReqProductCode, mid::kProductCode}, std::pair{mid::kReqFwRev, mid::kFirmwareRev},
        std::pair{mid::kReqHardwareVersion, mid::kHardwareVersion},
        std::pair{mid::kReqConfiguration, mid::kConfiguration}}) {
    auto r = request(transport, req, {}, rep);
    if (!r && is_link_error(r.error())) return r.error();
    // Error 0x04 (a request this generation does not implement) is the expected answer of many
    // MTi to one of these: debug, not a line in every start-up's journal.
    const bool unimplemented = !r && awaited_.error && !awaited_.payload.empty() && awaited_.payload[0] == 0x04;
    if (!r) logger()->log(unimplemented ? spdlog::level::debug : spdlog::level::info, "{}", r.error().message);
  }

  const std::uint64_t device_id = session_.device_id().value_or(0);
  const std::string output = configured_output(config_);
  bool legacy = output == "legacy" || (output == "auto" && is_legacy_device_id(device_id));
  if (!legacy) {
    bool unsupported = false;
    auto r = configure_mtdata2(transport, unsupported);
    if (!r && !(unsupported && output == "auto")) return r;
    legacy = !r;  // the device does not know SetOutputConfiguration: a legacy MTi
  }
  if (legacy)
    if (auto r = configure_legacy(transport); !r) return r;
  if (auto r = request(transport, mid::kGoToMeasurement, {}, mid::kGoToMeasurementAck); !r) return r.error();
  in_config_ = false;
  const DeviceInfo& info = session_.device();
  logger()->info("xsens-mti on {}: {} {} firmware {} at {} baud, {} {:g} Hz{}", port_,
                 info.product.empty() ? "MTi" : info.product, info.id, info.firmware.empty() ? "?" : info.firmware,
                 baud_, legacy ? "MTData" : "MTData2", session_.rate_hz(), used_reset_ ? " (after Reset)" : "");
  return {};
}

Expected<void> XsensDriver::stream(Transport& transport, const std::atomic<bool>& stop) {
  const double rate = session_.rate_hz();
  const std::int64_t silence =
      std::max(timing_.min_silence_ns, rate > 0.0 ? static_cast<std::int64_t>(10e9 / rate) : std::int64_t{0});
  const StreamEnd end = link_.stream(transport, stop, silence, &DecodeStats::samples);
  switch (end.why) {
    case StreamEnd::Why::kStopped:
      return {};
    case StreamEnd::Why::kLinkLost:
      return fail(end.error.code, "link lost while streaming: " + end.error.message);
    case StreamEnd::Why::kSilent:
      break;
  }
  return fail(Errc::kTimeout, "no sample for " + format_seconds(end.silent_ns) + received_summary());
}

void XsensDriver::halt(Transport& transport) {
  // Best effort and non-blocking: leave the device in Config so it stops streaming.
  const std::vector<std::uint8_t> frame = make_frame(mid::kGoToConfig);
  (void)link_.send(transport, frame);
  session_.finish(clock_.now_ns());
}

std::unique_ptr<Driver> make_driver(const DeviceConfig& config, SessionSink& sink, const core::Clock& clock) {
  return std::make_unique<XsensDriver>(config, sink, clock);
}

}  // namespace gaitd::drivers::xsens
