#include "drivers/xsens_mti/session.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "drivers/xsens_mti/hints.hpp"
#include "drivers/xsens_mti/xbus.hpp"

namespace gaitd::drivers::xsens {

namespace {

constexpr double kTicksPerSecond = 10000.0;               // SampleTimeFine (xbus.md §3)
constexpr std::uint32_t kDayTicks = 864000000;            // MTi-10/100 wrap after one day (xbus.md §3)
constexpr std::int64_t kMaxForwardTicks = kDayTicks / 2;  // larger steps are corruption, not a gap
constexpr std::int64_t kMaxCounterStep = 32768;           // u16 counter: a larger step is a step back
constexpr int kReanchorAfter = 3;                         // consecutive contradicting frames → re-anchor

// Physical bounds far beyond any MTi's ranges (±20 g, ±2000 °/s, ±8 G): a value outside them, or
// not finite, is a corrupted exponent that the 8-bit checksum missed, never a measurement.
constexpr double kMaxAcc = 1000.0;            // m/s²
constexpr double kMaxGyro = 100.0;            // rad/s
constexpr double kMaxMag = 100.0;             // a.u. (1 = the local field)
constexpr double kMaxAbsTemperature = 200.0;  // °C

bool within(const core::Vec3& v, double limit) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()) && v.cwiseAbs().maxCoeff() <= limit;
}

bool has_entry(const std::vector<OutputEntry>& entries, std::uint16_t type) {
  return std::any_of(entries.begin(), entries.end(),
                     [&](const OutputEntry& e) { return (e.xdi & xdi::kTypeMask) == type; });
}

}  // namespace

// Table 3 of the seed paper, profile "XS": the legacy MTi's ADXL-class accelerometer, ±5 g,
// 110 µg/√Hz, 30 Hz bandwidth. Calibrated floats: no quantisation of ours.
core::SensorInfo legacy_accel_info(double rate_hz) {
  core::SensorInfo info;
  info.model = "ADXL206";
  info.range = 5.0 * core::kStandardGravity;
  info.resolution = 0.0;
  info.noise_density = 110e-6 * core::kStandardGravity;
  info.bandwidth_hz = 30.0;
  info.rate_hz = rate_hz;
  return info;
}

// MTi 100-series datasheet values (MT0605P specification table): ±200 m/s² standard full range,
// 60 µg/√Hz, 375 Hz. The on-board strapdown integration band-limits the output to half the output
// rate (Xsens knowledge base "RMS noise of accelerometers and gyroscopes"), so the effective
// bandwidth is the smaller of the two.
core::SensorInfo mti100_accel_info(double rate_hz) {
  core::SensorInfo info;
  info.model = "MTi-100 series";
  info.range = 200.0;
  info.resolution = 0.0;
  info.noise_density = 60e-6 * core::kStandardGravity;
  info.bandwidth_hz = rate_hz > 0.0 ? std::min(375.0, rate_hz / 2.0) : 375.0;
  info.rate_hz = rate_hz;
  return info;
}

// Raw mode (OutputMode 0x4000): unsigned 16-bit ADC words centred on 32768. The per-device
// calibration lives in the device and is not readable through the documented protocol, so these
// are nominal full-scale conversions (±5 g, ±300 °/s, ±750 mGauss over the ADC range) — good to a
// few per cent, documented as approximate in docs/devices/xsens_mti.md.
core::IntrinsicCalibration legacy_raw_accel_calibration() {
  core::IntrinsicCalibration c;
  c.offset = core::Vec3::Constant(32768.0);
  c.sensitivity = core::Vec3::Constant(32768.0 / (5.0 * core::kStandardGravity));
  return c;
}
core::IntrinsicCalibration legacy_raw_gyro_calibration() {
  core::IntrinsicCalibration c;
  c.offset = core::Vec3::Constant(32768.0);
  c.sensitivity = core::Vec3::Constant(32768.0 / (300.0 * 3.14159265358979323846 / 180.0));
  return c;
}
core::IntrinsicCalibration legacy_raw_mag_calibration() {
  core::IntrinsicCalibration c;
  c.offset = core::Vec3::Constant(32768.0);
  c.sensitivity = core::Vec3::Constant(32768.0 / 0.75);  // counts per gauss
  return c;
}

XsensSession::XsensSession(SessionSink& sink, const SessionOptions& options) : sink_(sink), options_(options) {
  Expected<Hints> hints = parse_hints(options);
  if (!hints) throw std::invalid_argument("xsens-mti: " + hints.error().message);
  if (hints->output_mode) mode_ = *hints->output_mode;
  if (hints->output_settings) settings_ = *hints->output_settings;
  update_legacy_layout();
}

void XsensSession::on_bytes_in(std::span<const std::uint8_t> bytes, std::int64_t host_ns) {
  stats_.bytes += bytes.size();
  in_.push(bytes, [&](const Frame& frame) { handle_in(frame, host_ns); });
  sync_stats();
}

void XsensSession::on_bytes_out(std::span<const std::uint8_t> bytes) {
  out_.push(bytes, [&](const Frame& frame) { handle_out(frame); });
}

void XsensSession::sync_stats() {
  const FramerCounters& c = in_.counters();
  stats_.frames = c.frames;
  stats_.bad_checksum = c.bad_checksum;
  stats_.bad_length = c.bad_length + session_bad_length_;
  stats_.resyncs = c.resyncs;
  stats_.rejected_bytes = c.rejected_bytes;
}

double XsensSession::rate_hz() const {
  if (kind_ == OutputKind::kLegacy) {
    // A zero period is no rate (a corrupt or foreign Configuration): use the default 1152. Skip
    // factor 0xFFFF means polled output (xbus.md §2), which leaves the period as the best guess.
    const double period = period_ == 0 ? 1152.0 : double(period_);
    const double skip = skip_ == 0xFFFF ? 0.0 : double(skip_);
    return 115200.0 / (period * (skip + 1.0));
  }
  if (configured_rate_hz_ > 0.0) return configured_rate_hz_;
  if (ticks_per_sample_ != 0) return kTicksPerSecond / ticks_per_sample_;
  return 0.0;
}

void XsensSession::message_once(bool& flag, std::string_view text) {
  if (flag) return;
  flag = true;
  sink_.on_device_message(text);
}

void XsensSession::publish_device_info() {
  sink_.on_device_info(device_);
}

void XsensSession::set_device_id(std::uint64_t id) {
  if (device_id_ && *device_id_ == id) return;
  device_id_ = id;
  device_.id = device_name(id);
  publish_device_info();
  if (!streams_.empty()) update_stream();
}

void XsensSession::set_kind(OutputKind kind) {
  if (kind_ == kind) return;
  const bool switching = kind_ != OutputKind::kUnknown;
  kind_ = kind;
  if (switching) reanchor(timing_.last_host_ns);
  if (!streams_.empty()) update_stream();
}

void XsensSession::update_legacy_layout() {
  told_length_ = false;
  if (!mode_ || !settings_) {
    layout_.reset();
    return;
  }
  auto layout = legacy_layout(*mode_, *settings_);
  if (layout) {
    layout_ = *layout;
    told_bad_layout_ = false;
  } else {
    layout_.reset();
    message_once(told_bad_layout_, layout.error().message);
  }
}

void XsensSession::update_stream() {
  if (kind_ == OutputKind::kUnknown) return;
  core::StreamInfo info;
  info.device = device_name(device_id_.value_or(0));
  info.name = info.device + "/acc";
  info.driver = "xsens-mti";
  info.firmware = device_.firmware;
  const double rate = rate_hz();
  if (kind_ == OutputKind::kLegacy) {
    info.accel = legacy_accel_info(rate);
    const bool raw = layout_ && layout_->acc < 0 && layout_->raw >= 0;
    info.has_gyro = layout_ && (layout_->gyr >= 0 || layout_->raw >= 0);
    info.has_mag = layout_ && (layout_->mag >= 0 || layout_->raw >= 0);
    info.counter_modulus = layout_ && layout_->counter >= 0 ? 65536 : 0;
    if (raw) {
      info.accel_cal = legacy_raw_accel_calibration();
      if (layout_->gyr < 0) info.gyro_cal = legacy_raw_gyro_calibration();
      if (layout_->mag < 0) info.mag_cal = legacy_raw_mag_calibration();
    }
  } else {
    info.accel = mti100_accel_info(rate);
    info.has_gyro = seen_gyro_ || has_entry(output_configuration_, xdi::kRateOfTurn);
    info.has_mag = seen_mag_ || has_entry(output_configuration_, xdi::kMagneticField);
    info.counter_modulus = timing_.have_counter || has_entry(output_configuration_, xdi::kPacketCounter) ? 65536 : 0;
  }
  if (options_.accel_calibration) info.accel_cal = *options_.accel_calibration;
  info.mag_unit = info.has_mag ? core::MagUnit::kArbitrary : core::MagUnit::kNone;
  if (!streams_.empty() && streams_[0] == info) return;
  streams_.assign(1, info);
  sink_.on_stream(0, streams_[0]);
}

void XsensSession::handle_out(const Frame& frame) {
  const auto& p = frame.payload;
  switch (frame.mid) {
    case mid::kGoToConfig:
      link_ = LinkState::kConfigRequested;
      break;
    case mid::kWakeUpAck:
      link_ = LinkState::kConfig;
      break;  // the device stays in Config (xbus.md §2)
    case mid::kOutputMode:
      if (p.size() == 2) pending_mode_ = load_u16(p.data());
      break;
    case mid::kOutputSettings:
      if (p.size() == 4) pending_settings_ = load_u32(p.data());
      break;
    case mid::kPeriod:
      if (p.size() == 2) pending_period_ = load_u16(p.data());
      break;
    case mid::kOutputSkipFactor:
      if (p.size() == 2) pending_skip_ = load_u16(p.data());
      break;
    default:
      break;
  }
}

bool XsensSession::plausible(const Frame& frame) const {
  // A frame whose header bits were flipped can still pass the 8-bit checksum (two flips of one bit
  // position cancel). State changes must not follow such a frame: their messages have fixed sizes.
  switch (frame.mid) {
    case mid::kGoToConfigAck:
    case mid::kGoToMeasurementAck:
    case mid::kWakeUp:
    case mid::kResetAck:
      return frame.payload.empty();
    case mid::kError:
      return !frame.payload.empty() && frame.payload.size() <= 6;  // code 0x28 has 5 more bytes
    default:
      return true;
  }
}

bool XsensSession::accept_data_kind(OutputKind kind) {
  if (kind_ == kind || kind_ == OutputKind::kUnknown) {
    other_kind_streak_ = 0;
    set_kind(kind);
    return true;
  }
  // One data frame of the other family inside an established stream is a corrupted MID; a real
  // change of device (a concatenated file) shows several in a row.
  if (++other_kind_streak_ < kReanchorAfter) {
    ++session_bad_length_;
    return false;
  }
  other_kind_streak_ = 0;
  set_kind(kind);
  return true;
}

void XsensSession::handle_in(const Frame& frame, std::int64_t host_ns) {
  const auto& p = frame.payload;
  if (!plausible(frame)) {
    ++session_bad_length_;
    return;
  }
  switch (frame.mid) {
    case mid::kMtData2:
      handle_mtdata2(frame, host_ns);
      break;
    case mid::kMtData:
      handle_mtdata(frame, host_ns);
      break;
    case mid::kDeviceId:
    case mid::kInitMtResults:
      if (auto id = parse_device_id(p)) set_device_id(*id);
      break;
    case mid::kProductCode:
      device_.product = parse_product_code(p);
      publish_device_info();
      break;
    case mid::kFirmwareRev:
      if (auto fw = parse_firmware(p); !fw.empty()) {
        device_.firmware = fw;
        firmware_from_reply_ = true;
        publish_device_info();
        if (!streams_.empty()) update_stream();
      }
      break;
    case mid::kHardwareVersion:
      device_.hardware = parse_hardware_version(p);
      publish_device_info();
      break;
    case mid::kConfiguration:
      if (auto c = Configuration::parse(p)) {
        configuration_ = *c;
        set_device_id(c->device_id != 0 ? c->device_id : c->master_id);
        period_ = c->period;
        skip_ = c->skip_factor;
        mode_ = c->output_mode;
        settings_ = c->output_settings;
        update_legacy_layout();
        // Mk4/5 devices carry their firmware in the tail (SDK xsdeviceconfiguration.c); .mtb files
        // have no FirmwareRev message (xbus.md §6).
        if (!firmware_from_reply_ && !is_legacy_device_id(c->device_id) && (c->tail[2] | c->tail[3] | c->tail[4])) {
          char text[24];
          std::snprintf(text, sizeof text, "%u.%u.%u", c->tail[2], c->tail[3], c->tail[4]);
          device_.firmware = text;
          publish_device_info();
        }
        if (layout_ && c->data_length != 0 && c->data_length != layout_->length) {
          char text[160];
          std::snprintf(text, sizeof text,
                        "Configuration says MTData is %u bytes but output mode 0x%04X / settings 0x%08X give %zu",
                        c->data_length, *mode_, *settings_, layout_->length);
          sink_.on_device_message(text);
        }
        if (!streams_.empty()) update_stream();
      } else {
        ++session_bad_length_;
      }
      break;
    case mid::kGoToConfigAck:
      link_ = LinkState::kConfig;
      break;
    case mid::kGoToMeasurementAck:
      link_ = LinkState::kMeasurement;
      reanchor(host_ns);
      break;
    case mid::kWakeUp:
    case mid::kResetAck:
      // The device restarted: whatever follows is a new measurement run (xbus.md §2 WakeUp).
      link_ = LinkState::kUnknown;
      reanchor(host_ns);
      break;
    case mid::kOutputModeAck:
      if (p.size() == 2) {
        mode_ = load_u16(p.data());
      } else if (p.empty() && pending_mode_) {
        mode_ = *pending_mode_;
      }
      pending_mode_.reset();
      // OutputMode exists on the legacy MTi (deprecated on Mk4, xbus.md §2)
      if (kind_ == OutputKind::kUnknown) set_kind(OutputKind::kLegacy);
      update_legacy_layout();
      if (!streams_.empty()) update_stream();
      break;
    case mid::kOutputSettingsAck:
      if (p.size() == 4) {
        settings_ = load_u32(p.data());
      } else if (p.empty() && pending_settings_) {
        settings_ = *pending_settings_;
      }
      pending_settings_.reset();
      if (kind_ == OutputKind::kUnknown) set_kind(OutputKind::kLegacy);
      update_legacy_layout();
      if (!streams_.empty()) update_stream();
      break;
    case mid::kPeriodAck:
      if (p.size() == 2) {
        period_ = load_u16(p.data());
      } else if (p.empty() && pending_period_) {
        period_ = *pending_period_;
      }
      pending_period_.reset();
      if (period_ == 0) period_ = 1152;  // never divide by a corrupt zero
      if (!streams_.empty()) update_stream();
      break;
    case mid::kOutputSkipFactorAck:
      if (p.size() == 2) {
        skip_ = load_u16(p.data());
      } else if (p.empty() && pending_skip_) {
        skip_ = *pending_skip_;
      }
      pending_skip_.reset();
      if (!streams_.empty()) update_stream();
      break;
    case mid::kOutputConfigurationAck:
      if (auto entries = parse_output_configuration(p)) {
        output_configuration_ = std::move(*entries);
        acc_xdi_ = gyro_xdi_ = mag_xdi_ = 0;  // formats may have changed
        configured_rate_hz_ = 0.0;
        ticks_per_sample_ = 0;
        for (const OutputEntry& e : output_configuration_) {
          const auto type = e.xdi & xdi::kTypeMask;
          if (type != xdi::kAcceleration && type != xdi::kDeltaV) continue;
          // 0x0000 / 0xFFFF = "maximum" (xbus.md §2): the rate is then taken from the timestamps.
          if (e.frequency == 0 || e.frequency == 0xFFFF) break;
          configured_rate_hz_ = e.frequency;
          if (10000 % e.frequency == 0) ticks_per_sample_ = 10000 / e.frequency;
          break;
        }
        set_kind(OutputKind::kMtData2);
        if (!streams_.empty()) update_stream();
      } else {
        ++session_bad_length_;
      }
      break;
    case mid::kError:
      ++stats_.device_errors;
      sink_.on_device_message(describe_error(p));
      break;
    case mid::kWarning: {
      ++stats_.device_errors;
      std::string text = "Warning";
      if (p.size() >= 4) {
        char code[24];
        std::snprintf(code, sizeof code, " %u", load_u32(p.data()));
        text += code;
        text += ": ";
        text += parse_product_code(p.subspan(4));  // char[128], NUL/space padded
      }
      sink_.on_device_message(text);
      break;
    }
    default:
      if (message_name(frame.mid) == nullptr) ++stats_.unknown;
      break;
  }
  if (observer_) observer_->on_frame(frame);
}

void XsensSession::reanchor(std::int64_t host_ns) {
  if (pending_valid_) {
    pending_valid_ = false;
    emit_mtdata2(pending_, pending_host_ns_, 0);
  }
  others_since_sample_ = 0;
  acc_xdi_ = gyro_xdi_ = mag_xdi_ = 0;
  if (!timing_.anchored) return;
  // Device time of the next run continues after the last sample; the gap is the host time that
  // passed (at least one sample period, so t stays strictly increasing in replays without host time).
  const double rate = rate_hz();
  const double period = rate > 0.0 ? 1.0 / rate : 0.01;
  const double gap = host_ns > timing_.last_host_ns ? double(host_ns - timing_.last_host_ns) * 1e-9 : 0.0;
  const double offset = timing_.last_t + std::max(period, gap);
  const std::int64_t last_host = timing_.last_host_ns;
  timing_ = Timing{};
  timing_.t_offset = offset;
  timing_.last_t = offset;
  timing_.last_host_ns = last_host;
}

bool XsensSession::advance_timing(bool has_ticks, std::uint32_t fine, bool has_coarse, std::uint32_t coarse,
                                  bool has_counter, std::uint16_t counter, std::uint32_t others, std::int64_t host_ns,
                                  core::RawSample& out) {
  Timing& t = timing_;
  const double rate = rate_hz();
  const double period = rate > 0.0 ? 1.0 / rate : 0.0;
  if (!t.anchored) {
    const double offset = t.t_offset;
    t = Timing{};
    t.anchored = true;
    t.t_offset = offset;
    t.have_ticks = has_ticks;
    t.have_coarse = has_coarse;
    t.have_counter = has_counter;
    t.last_fine = fine;
    t.last_coarse = coarse;
    t.last_counter = counter;
    t.counter = counter;
    t.last_t = offset;
    t.last_host_ns = host_ns;
    out.t = offset;
    out.lost_before = 0;
    out.counter = t.counter;
    if (has_counter) out.flags |= core::kCounterValid;
    return true;
  }

  std::int64_t dt = -1;  // ticks since the previous message (−1: not comparable)
  // Timestamps configured once are in every message (xbus.md §2): one without them lost its XDI to
  // a corruption the checksum did not see.
  bool ok = (has_ticks || !t.have_ticks) && (has_counter || !t.have_counter);
  if (ok && has_ticks && t.have_ticks) {
    if (has_coarse && t.have_coarse) {
      // xbus.md §3: big timestamp = coarse + (fine mod 10000)/10000; immune to fine wraps.
      dt = (std::int64_t{coarse} * 10000 + fine % 10000) - (std::int64_t{t.last_coarse} * 10000 + t.last_fine % 10000);
    } else if (fine >= t.last_fine) {
      dt = fine - t.last_fine;
    } else if (t.last_fine < kDayTicks) {
      dt = std::int64_t{fine} + kDayTicks - t.last_fine;  // MTi-10/100 wrap after one day
    } else {
      dt = static_cast<std::uint32_t>(fine - t.last_fine);  // MTi-1/600 wrap at 2^32
    }
    if (dt <= 0 || dt > kMaxForwardTicks) ok = false;
  }
  std::int64_t dc = -1;
  if (ok && has_counter && t.have_counter) dc = static_cast<std::uint16_t>(counter - t.last_counter);

  std::uint64_t steps = 1;
  const std::uint32_t tps = ticks_per_sample_;
  if (ok && dt > 0 && tps != 0) {
    if (dt % tps != 0) {
      ok = false;
    } else {
      steps = static_cast<std::uint64_t>(dt / tps);
      if (dc >= 0) {
        // The PacketCounter counts every MTData2 message, GNSS and status-only ones included
        // (xbus.md §3): it advances by the samples (lost ones too, which the time shows) plus the
        // other messages, some of which may have been lost as well. Without such messages in the
        // stream it advances exactly once per sample. With them only the samples are a sure lower
        // bound: a sample message whose Acceleration XDI a blind checksum let through damaged reads
        // as a message without a sample, and must not make the next ones contradict the counter.
        const auto expected = static_cast<std::int64_t>(steps % 65536);
        ok = interleaved_ ? dc >= expected && dc != 0 : dc == expected;
      }
    }
  } else if (ok && dc >= 0) {
    // Counter only: every step beyond the messages seen is a lost sample (a lost GNSS message
    // cannot be told apart without SampleTimeFine).
    ok = dc >= std::int64_t{others} + 1 && dc <= kMaxCounterStep;
    steps = static_cast<std::uint64_t>(dc - others);
  }

  if (!ok) {
    if (++t.inconsistent_streak < kReanchorAfter) return false;
    // Several messages in a row disagree with the anchor: the anchor itself was wrong or the
    // device restarted its clock. Start again from this message, continuing device time.
    const double offset = t.last_t + (period > 0.0 ? period : 0.01);
    t = Timing{};
    t.t_offset = offset;
    return advance_timing(has_ticks, fine, has_coarse, coarse, has_counter, counter, others, host_ns, out);
  }
  t.inconsistent_streak = 0;

  // Without timestamps, time is counted in sample periods; a rate change mid-run starts a new
  // segment so time stays continuous (and exact within a segment).
  if (period != t.segment_period) {
    t.segment_start += double(t.index) * t.segment_period;
    t.index = 0;
    t.segment_period = period;
  }
  t.index += steps;
  if (t.have_ticks) {
    t.ticks += dt > 0 ? static_cast<std::uint64_t>(dt) : steps * tps;
    if (has_ticks) t.last_fine = fine;
    t.have_coarse = has_coarse;
    if (has_coarse) t.last_coarse = coarse;
  }
  if (has_counter) {
    t.counter += dc >= 0 ? static_cast<std::uint64_t>(dc) : steps;
    t.last_counter = counter;
    t.have_counter = true;
    out.flags |= core::kCounterValid;
  }
  out.counter = t.counter;
  out.lost_before =
      static_cast<std::uint32_t>(std::min<std::uint64_t>(steps - 1, std::numeric_limits<std::uint32_t>::max()));
  out.t = t.t_offset +
          (t.have_ticks ? double(t.ticks) / kTicksPerSecond : t.segment_start + double(t.index) * t.segment_period);
  t.last_t = out.t;
  t.last_host_ns = host_ns;
  return true;
}

void XsensSession::handle_mtdata2(const Frame& frame, std::int64_t host_ns) {
  // Unprompted MTData2 always carries BID 0xFF; polled data may echo 0x01 (xbus.md §1).
  if (frame.bid != kBidMaster && frame.bid != kBidFirst) {
    ++session_bad_length_;
    return;
  }
  if (!accept_data_kind(OutputKind::kMtData2)) return;
  ++data_messages_;
  if (link_ == LinkState::kConfigRequested || link_ == LinkState::kConfig) {
    ++ignored_in_config_;
    return;
  }
  Mtdata2Data& d = scratch_;
  if (parse_mtdata2(frame.payload, d) != Mtdata2Status::kOk) {
    ++session_bad_length_;
    return;
  }
  if (d.fields & kFieldDeviceId) set_device_id(d.device_id);
  if (!(d.fields & (kFieldAcceleration | kFieldDeltaV))) {
    // A GNSS, status-only, orientation-only or free-acceleration-only message: no sample. Its
    // SampleTimeFine may be another clock's (GNSS PVT carries the GNSS measurement time, xbus.md §8
    // pitfall 5), so it never moves the stream's time; its PacketCounter step is not a loss.
    if (d.fields & kFieldPacketCounter) {
      interleaved_ = true;
      ++others_since_sample_;
    }
    note_without_sample(d);
    return;
  }
  if (rate_hz() == 0.0 && !pending_valid_ && !(timing_.anchored)) {
    pending_ = d;
    pending_host_ns_ = host_ns;
    pending_valid_ = true;
    others_since_sample_ = 0;
    return;
  }
  if (pending_valid_) {
    // No output configuration seen: the first two samples tell the sample period. The counter
    // step between them includes the messages without a sample that came in between.
    if ((pending_.fields & d.fields & kFieldSampleTimeFine) && ticks_per_sample_ == 0) {
      const std::int64_t dt = std::int64_t{d.sample_time_fine} - pending_.sample_time_fine;
      std::int64_t steps = 1;
      if (pending_.fields & d.fields & kFieldPacketCounter)
        steps =
            std::int64_t{static_cast<std::uint16_t>(d.packet_counter - pending_.packet_counter)} - others_since_sample_;
      if (dt > 0 && steps > 0 && dt % steps == 0 && dt / steps <= 10000)
        ticks_per_sample_ = static_cast<std::uint32_t>(dt / steps);
    }
    if (ticks_per_sample_ == 0) {
      message_once(told_rate_, "MTData2 rate unknown (no output configuration, no SampleTimeFine): assuming 100 Hz");
      configured_rate_hz_ = 100.0;  // the factory default (xbus.md §3 "Defaults out of the box")
    }
    pending_valid_ = false;
    emit_mtdata2(pending_, pending_host_ns_, 0);
  }
  if (emit_mtdata2(d, host_ns, others_since_sample_)) others_since_sample_ = 0;
}

void XsensSession::note_without_sample(const Mtdata2Data& d) {
  if (d.fields & kFieldGnss)
    ++gnss_messages_;
  else
    ++other_messages_;
  seen_free_acc_ |= (d.fields & kFieldFreeAcceleration) != 0;
  seen_orientation_ |= (d.fields & kFieldOrientation) != 0;
  // Outputs at a higher rate than Acceleration leave it out of some messages; only a run of them
  // before any sample says that the configuration has none.
  if (stats_.data_frames == 0 && !pending_valid_ && gnss_messages_ + other_messages_ == 16)
    message_once(told_no_acc_, missing_specific_force());
}

std::string XsensSession::missing_specific_force() const {
  std::string text = "MTData2 without Acceleration (XDI 0x4020) or DeltaV (0x4010): no accelerometer samples";
  if (seen_free_acc_)
    text +=
        "; it has FreeAcceleration (0x4030), which is gravity-removed and in the earth frame, not the specific "
        "force gaitd needs";
  else if (seen_orientation_)
    text += "; it has orientation only";
  text +=
      ". Add Acceleration to the device's output configuration (MT Manager: Device Settings, Output "
      "Configuration, Inertial data, Acceleration), or let gaitd configure the device";
  return text;
}

void XsensSession::finish(std::int64_t /*host_ns*/) {
  if (pending_valid_) {
    // A stream of a single sample: nothing tells the rate, and nothing needs it (t = 0).
    pending_valid_ = false;
    if (ticks_per_sample_ == 0 && configured_rate_hz_ == 0.0) {
      message_once(told_rate_, "MTData2 rate unknown (no output configuration, a single sample): assuming 100 Hz");
      configured_rate_hz_ = 100.0;
    }
    emit_mtdata2(pending_, pending_host_ns_, 0);
  }
  in_.discard();
  sync_stats();
}

Error XsensSession::no_samples() const {
  char text[480];
  if (stats_.bytes == 0) return make_error(Errc::kCorrupt, "the input is empty");
  // Another device's bytes hold no Xbus frame, or now and then one by chance (FA FF, a matching
  // checksum): either way nearly all of it is rejected.
  if (stats_.frames == 0 || (data_messages_ == 0 && stats_.rejected_bytes > stats_.bytes / 2)) {
    std::snprintf(text, sizeof text,
                  "%llu of %llu bytes are not Xbus frames (FA FF ...): not an Xsens MTi stream (Shimmer3 Bluetooth "
                  "bytes need --driver shimmer3, a Shimmer3 SD-card file --driver shimmer3-sd)",
                  static_cast<unsigned long long>(stats_.rejected_bytes),
                  static_cast<unsigned long long>(stats_.bytes));
    return make_error(Errc::kInvalidArgument, text);
  }
  if (data_messages_ == 0) {
    std::snprintf(text, sizeof text,
                  "%llu Xbus frames but no MTData2 (0x36) or MTData (0x32) message: the input holds no measurement "
                  "data",
                  static_cast<unsigned long long>(stats_.frames));
    return make_error(Errc::kCorrupt, text);
  }
  if (kind_ == OutputKind::kLegacy && !layout_)
    return make_error(Errc::kInvalidArgument,
                      "legacy MTData without a Configuration message at its head: give --output-mode and "
                      "--output-settings (calibrated data with a sample counter: --output-mode 0x0002 "
                      "--output-settings 0x00000001)");
  if (ignored_in_config_ == data_messages_)
    return make_error(Errc::kCorrupt,
                      "every data message arrived while the device was being configured (between GoToConfig and "
                      "GoToMeasurementAck): none belongs to a measurement");
  if (gnss_messages_ + other_messages_ > 0 && inconsistent_ == 0)
    return make_error(Errc::kUnsupported, missing_specific_force());
  std::snprintf(text, sizeof text,
                "none of the %llu data messages passed the checks (%llu inconsistent counters, times or values; "
                "bad_length %llu)",
                static_cast<unsigned long long>(data_messages_), static_cast<unsigned long long>(inconsistent_),
                static_cast<unsigned long long>(stats_.bad_length));
  return make_error(Errc::kCorrupt, text);
}

bool XsensSession::same_formats(const Mtdata2Data& d) {
  // The device keeps each output's format until it is reconfigured: a vector arriving in another
  // precision is a flipped format bit (with a compensating flip elsewhere), not data.
  auto check = [](std::uint16_t seen, std::uint16_t& established) {
    if (seen == 0) return true;
    if (established == 0) established = seen;
    return seen == established;
  };
  if (check(d.acc_xdi, acc_xdi_) && check(d.gyro_xdi, gyro_xdi_) && check(d.mag_xdi, mag_xdi_)) {
    format_streak_ = 0;
    return true;
  }
  // Several in a row: the formats really changed (e.g. files of two recordings concatenated).
  if (++format_streak_ < kReanchorAfter) return false;
  format_streak_ = 0;
  acc_xdi_ = d.acc_xdi;
  gyro_xdi_ = d.gyro_xdi;
  mag_xdi_ = d.mag_xdi;
  return true;
}

bool XsensSession::emit_mtdata2(const Mtdata2Data& d, std::int64_t host_ns, std::uint32_t others) {
  core::RawSample s;
  s.stream = 0;
  s.host_ns = host_ns;
  const double rate = rate_hz();
  // DeltaV is the integral of specific force over the sample interval, so DeltaV·rate is the mean
  // acceleration over it (used only when Acceleration itself is not configured, e.g. IMU defaults).
  s.acc = (d.fields & kFieldAcceleration) ? d.acc : core::Vec3(d.delta_v * rate);
  const bool physical = within(s.acc, kMaxAcc) && (!(d.fields & kFieldRateOfTurn) || within(d.gyro, kMaxGyro)) &&
                        (!(d.fields & kFieldMagneticField) || within(d.mag, kMaxMag)) &&
                        (!(d.fields & kFieldTemperature) || std::abs(d.temperature) <= kMaxAbsTemperature);
  if (!physical || !same_formats(d)) {
    ++inconsistent_;
    ++session_bad_length_;
    return false;
  }
  if (!advance_timing(d.fields & kFieldSampleTimeFine, d.sample_time_fine, d.fields & kFieldSampleTimeCoarse,
                      d.sample_time_coarse, d.fields & kFieldPacketCounter, d.packet_counter, others, host_ns, s)) {
    ++inconsistent_;
    ++session_bad_length_;
    return false;
  }
  bool layout_changed = streams_.empty();
  if (d.fields & kFieldRateOfTurn) {
    s.gyro = d.gyro;
    s.flags |= core::kGyroValid;
    layout_changed |= !seen_gyro_;
    seen_gyro_ = true;
  }
  if (d.fields & kFieldMagneticField) {
    s.mag = d.mag;
    s.flags |= core::kMagValid;
    layout_changed |= !seen_mag_;
    seen_mag_ = true;
  }
  if (d.fields & kFieldTemperature) {
    s.temperature = d.temperature;
    s.flags |= core::kTemperatureValid;
  }
  if ((d.fields & kFieldStatusWord) && (d.status_word & (kStatusAccClipMask | kStatusClippingIndication)))
    s.flags |= core::kDeviceClipped;
  if ((d.fields & kFieldStatusWord) && (d.status_word & kStatusGyrClipMask)) s.flags |= core::kGyroClipped;
  if (layout_changed) update_stream();
  ++stats_.data_frames;
  ++stats_.samples;
  stats_.lost_samples += s.lost_before;
  sink_.on_sample(s);
  return true;
}

void XsensSession::handle_mtdata(const Frame& frame, std::int64_t host_ns) {
  if (frame.bid != kBidMaster && frame.bid != kBidFirst) {
    ++session_bad_length_;
    return;
  }
  if (!accept_data_kind(OutputKind::kLegacy)) return;
  ++data_messages_;
  if (link_ == LinkState::kConfigRequested || link_ == LinkState::kConfig) {
    ++ignored_in_config_;
    return;
  }
  if (!layout_) {
    ++stats_.unknown;
    message_once(told_no_layout_,
                 "legacy MTData without a known output mode/settings (no Configuration message in the stream): "
                 "give --output-mode and --output-settings");
    return;
  }
  LegacyData& d = legacy_;
  if (!parse_mtdata(frame.payload, *layout_, d)) {
    ++session_bad_length_;
    if (!told_length_) {
      char text[160];
      std::snprintf(text, sizeof text, "MTData payload of %zu bytes, output mode 0x%04X / settings 0x%08X give %zu",
                    frame.payload.size(), layout_->mode, layout_->settings, layout_->length);
      message_once(told_length_, text);
    }
    return;
  }
  if (!(d.fields & (kLegacyAcc | kLegacyRaw))) {
    if (!told_no_acc_) {
      char text[120];
      std::snprintf(text, sizeof text, "legacy output mode 0x%04X carries no acceleration: no samples", layout_->mode);
      message_once(told_no_acc_, text);
    }
    return;
  }
  core::RawSample s;
  s.stream = 0;
  s.host_ns = host_ns;
  const bool physical = (!(d.fields & kLegacyAcc) || within(d.acc, kMaxAcc)) &&
                        (!(d.fields & kLegacyGyr) || within(d.gyr, kMaxGyro)) &&
                        (!(d.fields & kLegacyMag) || within(d.mag, kMaxMag)) &&
                        (!(d.fields & kLegacyTemperature) || std::abs(d.temperature) <= kMaxAbsTemperature);
  if (!physical || !advance_timing(false, 0, false, 0, d.fields & kLegacyCounter, d.counter, 0, host_ns, s)) {
    ++inconsistent_;
    ++session_bad_length_;
    return;
  }
  if (d.fields & kLegacyAcc) {
    s.acc = d.acc;
  } else {
    s.acc = d.raw_acc;
    s.flags |= core::kAccInCounts;
  }
  if (d.fields & kLegacyGyr) {
    s.gyro = d.gyr;
    s.flags |= core::kGyroValid;
  } else if (d.fields & kLegacyRaw) {
    s.gyro = d.raw_gyr;
    s.flags |= core::kGyroValid | core::kGyroInCounts;
  }
  if (d.fields & kLegacyMag) {
    s.mag = d.mag;
    s.flags |= core::kMagValid;
  } else if (d.fields & kLegacyRaw) {
    s.mag = d.raw_mag;
    s.flags |= core::kMagValid | core::kMagInCounts;
  }
  if (d.fields & kLegacyTemperature) {
    s.temperature = d.temperature;
    s.flags |= core::kTemperatureValid;
  }
  if (streams_.empty()) update_stream();
  ++stats_.data_frames;
  ++stats_.samples;
  stats_.lost_samples += s.lost_before;
  sink_.on_sample(s);
}

}  // namespace gaitd::drivers::xsens
