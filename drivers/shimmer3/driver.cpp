#include "drivers/shimmer3/driver.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <spdlog/spdlog.h>

#include "drivers/common/log.hpp"
#include "drivers/common/time.hpp"

namespace gaitd::drivers::shimmer3 {

namespace {

std::shared_ptr<spdlog::logger> logger() { return component_logger(kLogComponent); }

}  // namespace

std::optional<ConfigProblem> plan_from_config(const DeviceConfig& config, DriverPlan& plan) {
  plan = DriverPlan{};
  plan.rate_hz = config.rate_hz == 0.0 ? 512.0 : config.rate_hz;
  plan.ticks = rate_to_ticks(plan.rate_hz);
  if (plan.ticks == 0)
    return ConfigProblem{"rate_hz",
                         std::to_string(config.rate_hz) + " Hz is not a Shimmer3 rate (32768 Hz / 1..65535 ticks)"};
  if (!config.sensors.empty()) {
    plan.ln_accel = plan.wr_accel = plan.mag = plan.gyro = false;
    for (const std::string& s : config.sensors) {
      if (s == "accel_ln")
        plan.ln_accel = true;
      else if (s == "accel_wr")
        plan.wr_accel = true;
      else if (s == "mag")
        plan.mag = true;
      else if (s == "gyro")
        plan.gyro = true;
      else
        return ConfigProblem{"sensors", "unknown Shimmer3 sensor '" + s + "' (accel_ln, accel_wr, mag, gyro)"};
    }
    if (!plan.ln_accel && !plan.wr_accel)
      return ConfigProblem{"sensors", "a Shimmer3 stream needs accel_ln or accel_wr"};
  }
  plan.wr_range_g = configured_wr_range_g(config);
  if (plan.wr_accel && !wr_range_code(plan.wr_range_g, ImuGeneration::kLsm303dlhc))
    return ConfigProblem{std::string(kKeyWrRange), std::to_string(plan.wr_range_g) + " (the LSM303 ranges are 2, 4, 8, 16 g)"};
  return std::nullopt;
}

Shimmer3Driver::Shimmer3Driver(const DeviceConfig& config, SessionSink& sink, const core::Clock& clock,
                               DriverTiming timing)
    : config_(config),
      clock_(clock),
      timing_(timing),
      session_(sink, SessionOptions{}),
      link_(session_, clock, timing.read_slice_ns) {}

Error Shimmer3Driver::link_error(const Error& error, const std::string& doing) const {
  if (error.code == Errc::kClosed) return make_error(Errc::kClosed, where() + ": device vanished while " + doing);
  return make_error(error.code, where() + ": link failed while " + doing + ": " + error.message);
}

Expected<void> Shimmer3Driver::write(Transport& transport, const std::vector<std::uint8_t>& bytes) {
  Expected<void> written = link_.send(transport, bytes);
  if (!written) return link_error(written.error(), std::string("sending ") + command_name(bytes[0]));
  return {};
}

Expected<Shimmer3Driver::Outcome> Shimmer3Driver::command(Transport& transport, const std::vector<std::uint8_t>& bytes,
                                                          int attempts) {
  for (int attempt = 0; attempt < attempts; ++attempt) {
    if (Expected<void> w = write(transport, bytes); !w) return w.error();
    const std::uint64_t seq = session_.last_command_seq();
    Expected<bool> answered = link_.pump(transport, timing_.command_timeout_ns,
                                   [&] { return session_.command_status(seq) != CommandStatus::kPending; });
    if (!answered) return link_error(answered.error(), std::string("waiting for ") + command_name(bytes[0]));
    switch (session_.command_status(seq)) {
      case CommandStatus::kAcked:
      case CommandStatus::kAnswered:
        return Outcome::kDone;
      case CommandStatus::kNacked:
        return Outcome::kNacked;
      default:
        break;  // timed out or overtaken: try again
    }
  }
  return Outcome::kTimedOut;
}

Expected<void> Shimmer3Driver::require(Transport& transport, const std::vector<std::uint8_t>& bytes, const char* why) {
  Expected<Outcome> outcome = command(transport, bytes, timing_.attempts);
  if (!outcome) return outcome.error();
  if (*outcome == Outcome::kNacked && session_.firmware() && session_.firmware()->supports_nack()) {
    // Current firmware refuses configuration while sensing (§1.2): stop and try once more.
    halt(transport);
    outcome = command(transport, bytes, 1);
    if (!outcome) return outcome.error();
  }
  const std::string what = std::string(command_name(bytes[0])) + " (" + hex_byte(bytes[0]) + ")";
  if (*outcome == Outcome::kNacked)
    return make_error(Errc::kProtocol, where() + ": device refused " + what + " with NACK (" + why + ")");
  if (*outcome == Outcome::kTimedOut)
    return make_error(Errc::kTimeout, where() + ": no answer to " + what + " within " +
                                          format_seconds(timing_.command_timeout_ns) + " (" + why + ")");
  return {};
}

Expected<void> Shimmer3Driver::start(Transport& transport) {
  port_ = transport.describe();
  session_.set_source(port_);
  session_.new_link();
  DriverPlan plan;
  if (auto problem = plan_from_config(config_, plan))
    return make_error(Errc::kInvalidArgument, where() + ": " + problem->key + ": " + problem->why);

  // §6: the first command after connect may be garbage or lost. JAVA sends a dummy
  // GET_SAMPLING_RATE and throws away whatever comes back.
  transport.flush_input();
  if (Expected<void> w = write(transport, {op::kGetSamplingRate}); !w) return w.error();
  const std::uint64_t dummy = session_.last_command_seq();
  Expected<bool> got = link_.pump(transport, timing_.dummy_timeout_ns,
                            [&] { return session_.command_status(dummy) != CommandStatus::kPending; });
  if (!got) return link_error(got.error(), "waiting for the dummy read");
  // Let stragglers arrive, then drop what was not read.
  std::uint64_t seen = session_.stats().bytes;
  for (int i = 0; i < 20; ++i) {
    got = link_.pump(transport, timing_.quiet_ns, [&] { return session_.stats().bytes != seen; });
    if (!got) return link_error(got.error(), "draining after the dummy read");
    if (!*got) break;
    seen = session_.stats().bytes;
  }
  transport.flush_input();

  if (Expected<void> r = require(transport, {op::kGetShimmerVersion}, "is it a Shimmer3, switched on and paired?"); !r)
    return r;
  const std::uint8_t hw = session_.hardware_id().value_or(0);
  if (hw != kHwShimmer3 && hw != kHwShimmer3R)
    return make_error(Errc::kUnsupported, where() + ": hardware version " + std::to_string(hw) +
                                              " is not a Shimmer3 (3) or Shimmer3R (10)");
  if (Expected<void> r = require(transport, {op::kGetFwVersion}, "firmware version"); !r) return r;
  const FirmwareVersion fw = session_.firmware().value_or(FirmwareVersion{});
  if (fw.id != kFwBtStream && fw.id != kFwLogAndStream)
    return make_error(Errc::kUnsupported,
                      where() + ": " + fw.name() + " does not stream over Bluetooth (needs BtStream or LogAndStream)");

  // The daughter card tells the IMU generation, hence mag byte order and defaults (§4).
  Expected<Outcome> card = command(transport, {op::kGetDaughterCardId, 3, 0}, timing_.attempts);
  if (!card) return card.error();
  if (*card != Outcome::kDone)
    return make_error(Errc::kTimeout, where() +
                                          ": no answer to GET_DAUGHTER_CARD_ID (0x66): the IMU generation "
                                          "(LSM303DLHC or LSM303AHTR) decides how packets decode");
  const ImuGeneration imu = session_.imu();

  if (fw.supports_crc()) {
    // Two CRC bytes rather than JAVA's one: a corrupted packet slips through with 2^-16 instead of
    // 2^-8, for one byte per packet (§1.2).
    Expected<Outcome> crc = command(transport, {op::kSetCrc, 2}, timing_.attempts);
    if (!crc) return crc.error();
  }
  if (fw.id == kFwLogAndStream && !session_.mac_known()) {
    // The Bluetooth MAC names the device "shimmer3-XXXX" (NV_MAC_ADDRESS, §7). Optional.
    Expected<Outcome> mac =
        command(transport,
                {op::kGetInfomem, kInfomemMacLength, static_cast<std::uint8_t>(kInfomemMacOffset & 0xFF),
                 static_cast<std::uint8_t>(kInfomemMacOffset >> 8)},
                1);
    if (!mac) return mac.error();
  }

  std::uint32_t sensors = 0;
  if (plan.ln_accel) sensors |= kSensorLnAccel;
  if (plan.wr_accel) sensors |= kSensorWrAccel;
  if (plan.mag) sensors |= kSensorMag;
  if (plan.gyro) sensors |= kSensorGyro;
  const auto byte = [](std::uint32_t v, int i) { return static_cast<std::uint8_t>((v >> (8 * i)) & 0xFF); };
  if (Expected<void> r =
          require(transport, {op::kSetSensors, byte(sensors, 0), byte(sensors, 1), byte(sensors, 2)}, "enable sensors");
      !r)
    return r;
  if (Expected<void> r =
          require(transport, {op::kSetSamplingRate, byte(plan.ticks, 0), byte(plan.ticks, 1)}, "sampling rate");
      !r)
    return r;
  if (plan.wr_accel) {
    // The LSM303AH takes the FS code as is: 0,2,3,1 for ±2/4/8/16 g (§1.3 gotcha).
    const std::uint8_t code = *wr_range_code(plan.wr_range_g, imu);
    if (Expected<void> r = require(transport, {op::kSetWrAccelRange, code}, "WR accel range"); !r) return r;
    if (Expected<void> r = require(transport, {op::kSetWrAccelRate, wr_rate_code(plan.rate_hz, imu)}, "WR accel rate");
        !r)
      return r;
  }
  if (plan.mag) {
    if (Expected<void> r = require(transport, {op::kSetMagRate, mag_rate_code(plan.rate_hz, imu)}, "mag rate"); !r)
      return r;
  }
  if (plan.gyro) {
    if (Expected<void> r = require(transport, {op::kSetGyroRate, gyro_rate_divider(plan.rate_hz)}, "gyro rate"); !r)
      return r;
  }

  // Calibration for the ranges just set (LogAndStream answers with the configured range's block, §5.2).
  if (fw.id == kFwLogAndStream) {
    if (Expected<void> r = require(transport, {op::kGetAllCalibration}, "calibration"); !r) return r;
  } else {
    if (plan.ln_accel)
      if (Expected<void> r = require(transport, {op::kGetLnAccelCal}, "LN accel calibration"); !r) return r;
    if (plan.wr_accel)
      if (Expected<void> r = require(transport, {op::kGetWrAccelCal}, "WR accel calibration"); !r) return r;
    if (plan.mag)
      if (Expected<void> r = require(transport, {op::kGetMagCal}, "mag calibration"); !r) return r;
    if (plan.gyro)
      if (Expected<void> r = require(transport, {op::kGetGyroCal}, "gyro calibration"); !r) return r;
  }

  if (Expected<void> r = require(transport, {op::kInquiry}, "packet layout"); !r) return r;
  const std::optional<PacketLayout>& layout = session_.layout();
  if (!layout)
    return make_error(Errc::kProtocol, where() + ": the inquiry response lists channels this driver cannot decode");
  if ((plan.ln_accel && !layout->ln_accel.present) || (plan.wr_accel && !layout->wr_accel.present) ||
      (plan.mag && !layout->mag.present) || (plan.gyro && !layout->gyro.present))
    return make_error(Errc::kProtocol, where() + ": the device did not enable every sensor asked for (inquiry lists " +
                                           std::to_string(session_.inquiry()->channels.size()) + " channels)");
  if (session_.sampling_ticks() != plan.ticks)
    return make_error(Errc::kProtocol, where() + ": the device runs at " + std::to_string(session_.sampling_ticks()) +
                                           " ticks, " + std::to_string(plan.ticks) + " were set");

  // START_STREAMING: the ack precedes the first packet (§6); data arriving also proves it started.
  const std::uint64_t frames_before = session_.stats().data_frames;
  if (Expected<void> w = write(transport, {op::kStartStreaming}); !w) return w.error();
  const std::uint64_t start = session_.last_command_seq();
  got = link_.pump(transport, timing_.command_timeout_ns, [&] {
    return session_.command_status(start) != CommandStatus::kPending || session_.stats().data_frames != frames_before;
  });
  if (!got) return link_error(got.error(), "waiting for START_STREAMING");
  const CommandStatus started = session_.command_status(start);
  if (started == CommandStatus::kNacked)
    return make_error(Errc::kProtocol, where() + ": device refused START_STREAMING with NACK");
  if (!*got || (started != CommandStatus::kAcked && session_.stats().data_frames == frames_before))
    return make_error(Errc::kTimeout, where() + ": no ack or data after START_STREAMING (0x07) within " +
                                          format_seconds(timing_.command_timeout_ns));
  // The rate is 32768 Hz / N ticks (shimmer3.md §2): a configured rate that is not one runs at the
  // nearest, and the user is told which (DEVICE's `rate` carries it too).
  const double actual = ticks_to_rate(plan.ticks);
  logger()->info("shimmer3 on {}: {} at {:g} Hz (32768 Hz / {})", port_,
                 session_.firmware().value_or(FirmwareVersion{}).name(), actual, plan.ticks);
  if (config_.rate_hz > 0.0 && std::abs(actual - config_.rate_hz) > 1e-9 * config_.rate_hz)
    logger()->warn("shimmer3 on {}: rate_hz = {:g} is not 32768 Hz / N; the device runs at {:.6g} Hz (N = {})", port_,
                   config_.rate_hz, actual, plan.ticks);
  return {};
}

Expected<void> Shimmer3Driver::stream(Transport& transport, const std::atomic<bool>& stop) {
  const StreamEnd end = link_.stream(transport, stop, timing_.silence_ns, &DecodeStats::data_frames);
  switch (end.why) {
    case StreamEnd::Why::kStopped:
      return {};
    case StreamEnd::Why::kLinkLost:
      return link_error(end.error, "streaming");
    case StreamEnd::Why::kSilent:
      break;
  }
  return make_error(Errc::kTimeout, where() + ": no data packet for " + format_seconds(end.silent_ns) +
                                        (end.bytes_arrived ? " (bytes arrive, none is a valid packet)" : ""));
}

void Shimmer3Driver::halt(Transport& transport) {
  // BtStream appends the ack to the last packet, LogAndStream acks and may send a few more
  // packets; JAVA waits 400 ms and flushes (§6). Best effort, bounded. Whatever the device sent
  // last is then complete: finish() decodes a final packet no byte followed.
  halt_and_drain(transport);
  session_.finish(clock_.now_ns());
}

void Shimmer3Driver::halt_and_drain(Transport& transport) {
  if (!write(transport, {op::kStopStreaming})) return;
  const std::uint64_t seq = session_.last_command_seq();
  const std::int64_t until = clock_.now_ns() + timing_.stop_drain_ns;
  if (!link_.pump(transport, timing_.stop_drain_ns, [&] { return session_.command_status(seq) != CommandStatus::kPending; }))
    return;
  std::uint64_t seen = session_.stats().bytes;
  for (int i = 0; i < 64 && clock_.now_ns() < until; ++i) {
    Expected<bool> more = link_.pump(transport, std::min(timing_.quiet_ns, until - clock_.now_ns()),
                               [&] { return session_.stats().bytes != seen; });
    if (!more || !*more) break;
    seen = session_.stats().bytes;
  }
}

}  // namespace gaitd::drivers::shimmer3
