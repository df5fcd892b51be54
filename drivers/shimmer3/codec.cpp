#include "drivers/shimmer3/codec.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <string>

#include "drivers/shimmer3/crc.hpp"

namespace gaitd::drivers::shimmer3 {

// ---------------------------------------------------------------------------------------------
// Inquiry and layout

Expected<Inquiry> parse_inquiry(std::span<const std::uint8_t> payload, std::uint8_t hw_id) {
  Inquiry inquiry;
  inquiry.config_count = hw_id == kHwShimmer3R ? 7 : 4;
  const std::size_t n_index = 2u + inquiry.config_count;
  if (payload.size() < n_index + 2)
    return make_error(Errc::kCorrupt, "inquiry response too short: " + std::to_string(payload.size()) + " bytes");
  const std::size_t n = payload[n_index];
  if (payload.size() < n_index + 2 + n)
    return make_error(Errc::kCorrupt, "inquiry response lists " + std::to_string(n) + " channels but has " +
                                          std::to_string(payload.size() - n_index - 2));
  inquiry.sampling_ticks = static_cast<std::uint16_t>(payload[0] | (payload[1] << 8));
  if (inquiry.sampling_ticks == 0) return make_error(Errc::kCorrupt, "inquiry response has a zero sampling divider");
  std::copy_n(payload.begin() + 2, inquiry.config_count, inquiry.config.begin());
  inquiry.buffer_size = payload[n_index + 1];
  inquiry.channels.assign(payload.begin() + static_cast<std::ptrdiff_t>(n_index + 2),
                          payload.begin() + static_cast<std::ptrdiff_t>(n_index + 2 + n));
  return inquiry;
}

Expected<Inquiry> parse_inquiry_response(std::span<const std::uint8_t> bytes, std::uint8_t hw_id) {
  if (!bytes.empty() && bytes[0] == kAck) bytes = bytes.subspan(1);
  if (bytes.empty() || bytes[0] != rsp::kInquiry)
    return make_error(Errc::kCorrupt, "an inquiry response starts with 02 (or FF 02)");
  return parse_inquiry(bytes.subspan(1), hw_id);
}

Expected<PacketLayout> make_layout(std::span<const std::uint8_t> channels, int timestamp_bytes, bool mag_le,
                                   int header_bytes) {
  if (timestamp_bytes != 2 && timestamp_bytes != 3)
    return make_error(Errc::kInvalidArgument, "timestamp width must be 2 or 3 bytes");
  PacketLayout layout;
  layout.timestamp_bytes = timestamp_bytes;
  layout.timestamp_offset = static_cast<std::uint16_t>(header_bytes);
  std::size_t offset = static_cast<std::size_t>(header_bytes + timestamp_bytes);
  std::array<std::uint8_t, 4> seen{};  // axes seen per triple
  std::array<bool, 256> used{};
  for (std::uint8_t id : channels) {
    const ChannelDesc desc = channel_desc(id, mag_le);
    if (desc.size == 0) return make_error(Errc::kUnsupported, "unknown channel id " + hex_byte(id) + " in the inquiry");
    if (used[id]) return make_error(Errc::kCorrupt, "channel id " + hex_byte(id) + " listed twice in the inquiry");
    used[id] = true;
    Triple* triple = nullptr;
    int base = 0;
    int which = -1;
    if (id <= 0x02) {
      triple = &layout.ln_accel, base = ch::kLnAccelX, which = 0;
    } else if (id >= 0x04 && id <= 0x06) {
      triple = &layout.wr_accel, base = ch::kWrAccelX, which = 1;
    } else if (id >= 0x07 && id <= 0x09) {
      triple = &layout.mag, base = ch::kMagX, which = 2;
    } else if (id >= 0x0A && id <= 0x0C) {
      triple = &layout.gyro, base = ch::kGyroX, which = 3;
    }
    if (triple != nullptr) {
      triple->axis[static_cast<std::size_t>(id - base)] = {static_cast<std::uint16_t>(offset), desc.type};
      ++seen[static_cast<std::size_t>(which)];
    }
    offset += desc.size;
  }
  const std::array<Triple*, 4> triples = {&layout.ln_accel, &layout.wr_accel, &layout.mag, &layout.gyro};
  static constexpr std::array<const char*, 4> kNames = {"LN accel", "WR accel", "mag", "gyro"};
  for (std::size_t i = 0; i < triples.size(); ++i) {
    if (seen[i] == 3)
      triples[i]->present = true;
    else if (seen[i] != 0)
      return make_error(Errc::kUnsupported, std::string("the inquiry lists only ") + std::to_string(seen[i]) +
                                                " of the 3 " + kNames[i] + " axes");
  }
  layout.size = offset;
  return layout;
}

// ---------------------------------------------------------------------------------------------
// Calibration

std::optional<CalBlock> parse_cal_block(std::span<const std::uint8_t, kCalBlockSize> bytes) {
  const bool all_ff = std::all_of(bytes.begin(), bytes.end(), [](std::uint8_t b) { return b == 0xFF; });
  const bool all_00 = std::all_of(bytes.begin(), bytes.end(), [](std::uint8_t b) { return b == 0x00; });
  if (all_ff || all_00) return std::nullopt;  // erased (0x5B) or never written: JAVA isAllFF / isAllZeros (§5.2)
  CalBlock block;
  for (std::size_t i = 0; i < 3; ++i) {
    block.offset[i] = static_cast<std::int16_t>((bytes[2 * i] << 8) | bytes[2 * i + 1]);
    block.sensitivity[i] = static_cast<std::int16_t>((bytes[6 + 2 * i] << 8) | bytes[6 + 2 * i + 1]);
  }
  for (std::size_t i = 0; i < 9; ++i) block.alignment[i] = static_cast<std::int8_t>(bytes[12 + i]);
  return block;
}

void write_cal_block(const CalBlock& block, std::span<std::uint8_t, kCalBlockSize> out) {
  for (std::size_t i = 0; i < 3; ++i) {
    const auto o = static_cast<std::uint16_t>(block.offset[i]);
    const auto k = static_cast<std::uint16_t>(block.sensitivity[i]);
    out[2 * i] = static_cast<std::uint8_t>(o >> 8);
    out[2 * i + 1] = static_cast<std::uint8_t>(o & 0xFF);
    out[6 + 2 * i] = static_cast<std::uint8_t>(k >> 8);
    out[6 + 2 * i + 1] = static_cast<std::uint8_t>(k & 0xFF);
  }
  for (std::size_t i = 0; i < 9; ++i) out[12 + i] = static_cast<std::uint8_t>(block.alignment[i]);
}

Expected<core::IntrinsicCalibration> to_intrinsic(const CalBlock& block, CalSensor sensor) {
  core::IntrinsicCalibration cal;
  // Gyro sensitivities travel as 100·LSB/(deg/s) (§5.2); RawSample gyro is rad/s.
  const double scale = sensor == CalSensor::kGyro ? (1.0 / 100.0) * (180.0 / std::numbers::pi) : 1.0;
  for (int i = 0; i < 3; ++i) {
    cal.offset[i] = block.offset[static_cast<std::size_t>(i)];
    cal.sensitivity[i] = block.sensitivity[static_cast<std::size_t>(i)] * scale;
    if (block.sensitivity[static_cast<std::size_t>(i)] == 0)
      return make_error(Errc::kCorrupt, "calibration block has a zero sensitivity");
  }
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) cal.alignment(r, c) = block.alignment[static_cast<std::size_t>(3 * r + c)] / 100.0;
  if (!(std::abs(cal.alignment.determinant()) > 1e-3))
    return make_error(Errc::kCorrupt, "calibration block has a singular alignment matrix");
  cal.from_device = true;
  return cal;
}

namespace {
CalBlock make_block(std::int16_t offset, std::array<std::int16_t, 3> sensitivity, std::array<std::int8_t, 9> r) {
  CalBlock block;
  block.offset = {offset, offset, offset};
  block.sensitivity = sensitivity;
  block.alignment = r;
  return block;
}
// Alignments of §5.3 (×100).
constexpr std::array<std::int8_t, 9> kKionixAlign = {0, -100, 0, -100, 0, 0, 0, 0, -100};
constexpr std::array<std::int8_t, 9> kDlhcAlign = {-100, 0, 0, 0, 100, 0, 0, 0, -100};
constexpr std::array<std::int8_t, 9> kAhAlign = {0, -100, 0, 100, 0, 0, 0, 0, -100};
constexpr std::array<std::int8_t, 9> kMpuAlign = {0, -100, 0, -100, 0, 0, 0, 0, -100};
}  // namespace

CalBlock default_cal_block(CalSensor sensor, ImuGeneration imu, std::uint8_t range_code) {
  const bool ah = imu == ImuGeneration::kLsm303ahtr;
  switch (sensor) {
    case CalSensor::kLnAccel:
      // KXRB5-2042: 1.5 V zero-g, 600 mV/g on a 3 V 12-bit ADC; KXTC9-2050: 1.65 V, 660 mV/g (§5.3).
      return ah ? make_block(2253, {92, 92, 92}, kKionixAlign) : make_block(2047, {83, 83, 83}, kKionixAlign);
    case CalSensor::kWrAccel: {
      const double g = wr_range_g(range_code, imu);
      std::int16_t k = 0;
      if (ah)
        k = g == 2 ? 1671 : g == 4 ? 836 : g == 8 ? 418 : 209;
      else
        k = g == 2 ? 1631 : g == 4 ? 815 : g == 8 ? 408 : 135;
      return make_block(0, {k, k, k}, ah ? kAhAlign : kDlhcAlign);
    }
    case CalSensor::kGyro: {
      static constexpr std::array<std::int16_t, 4> kSens = {13100, 6550, 3280, 1640};
      const std::int16_t k = kSens[range_code & 3];
      return make_block(0, {k, k, k}, kMpuAlign);
    }
    case CalSensor::kMag: {
      if (ah) return make_block(0, {667, 667, 667}, kAhAlign);
      static constexpr std::array<std::int16_t, 7> kXy = {1100, 855, 670, 450, 400, 330, 230};
      static constexpr std::array<std::int16_t, 7> kZ = {980, 760, 600, 400, 355, 295, 205};
      // BTS maps an invalid gain (0 or > 7) to 1 (§1.3 value maps).
      const std::size_t i = (range_code >= 1 && range_code <= 7) ? range_code - 1u : 0u;
      return make_block(0, {kXy[i], kXy[i], kZ[i]}, kDlhcAlign);
    }
  }
  return {};
}

core::IntrinsicCalibration default_calibration(CalSensor sensor, ImuGeneration imu, std::uint8_t range_code) {
  Expected<core::IntrinsicCalibration> cal = to_intrinsic(default_cal_block(sensor, imu, range_code), sensor);
  core::IntrinsicCalibration result = cal ? *cal : core::IntrinsicCalibration{};
  result.from_device = false;
  return result;
}

// ---------------------------------------------------------------------------------------------
// Timestamps

void TimestampUnwrapper::configure(int timestamp_bytes, std::uint32_t period_ticks) {
  const std::uint64_t modulus = timestamp_bytes == 2 ? (1u << 16) : (1u << 24);
  if (modulus != modulus_) reset();
  modulus_ = modulus;
  period_ = period_ticks;
}

void TimestampUnwrapper::reset() {
  have_prev_ = false;
  restart_ = false;
  held_ = false;
  prev_host_ns_ = 0;
  contradicted_ = 0;
}

bool TimestampUnwrapper::contradicted(std::uint64_t d, std::int64_t host_ns) const {
  if (host_ns <= 0 || prev_host_ns_ <= 0 || 2 * d <= modulus_) return false;
  const double claimed_s = static_cast<double>(d) / kTicksPerSecond;
  const double elapsed_s = static_cast<double>(std::max<std::int64_t>(host_ns - prev_host_ns_, 0)) * 1e-9;
  return claimed_s - elapsed_s > static_cast<double>(modulus_ / 2) / kTicksPerSecond;
}

std::uint64_t TimestampUnwrapper::reorder_window() const {
  // shimmer3.md §2: eight sample periods (a reorder swaps packets a few periods apart; a dropout
  // across the wrap is most of a modulus), clamped to modulus / 8 at very low rates.
  return period_ == 0 ? 0 : std::min<std::uint64_t>(8ull * period_, modulus_ / 8);
}

bool TimestampUnwrapper::invalid_zero(std::uint32_t raw, std::uint64_t d) const {
  // shimmer3.md §2: a 3-byte record is never stamped 0, so 00 00 00 marks one the firmware did not
  // stamp — unless the last one was within a second of the wrap (a wrap landing on zero), or the zero
  // is a slightly late packet from just after the previous wrap (the reorder test comes first). The
  // 2-byte counter wraps every 2 s, so a zero there is an ordinary value.
  if (raw != 0 || modulus_ != (1u << 24)) return false;
  const std::uint64_t w = reorder_window();
  if (w != 0 && d != 0 && modulus_ - d <= w) return false;
  return prev_raw_ < modulus_ - static_cast<std::uint64_t>(kTicksPerSecond);
}

TimestampUnwrapper::Step TimestampUnwrapper::push(std::uint32_t raw, std::int64_t host_ns) {
  raw &= static_cast<std::uint32_t>(modulus_ - 1);
  Step step;
  if (held_) {
    if (invalid_zero(raw, forward(raw))) {
      step.current = {Kind::kInvalidZero, prev_ticks_, 0};
      return step;
    }
    // Packets arrive in time order: if this one lies between the last accepted packet and the held
    // one (or in the same sample slot), the held timestamp cannot be true.
    const std::uint64_t dp = forward(raw);
    held_ = false;
    // Not at least one sample slot after the held one: the held timestamp is the damaged one.
    if (dp != 0 && dp < modulus_ - reorder_window() && steps_of(dp) <= steps_of(held_d_)) {
      // Its slot is covered by this packet's loss count. This packet is classified like any other:
      // it may be damaged as well.
      step.held = Step::Held::kDrop;
    } else {
      step.held = Step::Held::kRelease;
      step.held_result = accept(held_raw_, held_d_, held_host_ns_);
    }
  }
  step.current = classify(raw, host_ns);
  return step;
}

bool TimestampUnwrapper::release_held(Result& result) {
  if (!held_) return false;
  held_ = false;
  result = accept(held_raw_, held_d_, held_host_ns_);
  return true;
}

TimestampUnwrapper::Result TimestampUnwrapper::accept(std::uint32_t raw, std::uint64_t d, std::int64_t host_ns) {
  const std::uint64_t steps = steps_of(d);
  if (verify_ && period_ != 0) {
    const std::uint64_t grid = steps * period_;
    if ((grid > d ? grid - d : d - grid) > period_ / 4) {
      // Released for lack of contradiction but off the grid: a damaged low timestamp bit. Put it
      // on its sample slot so that the next packets are not measured from a wrong reference.
      d = grid;
      raw = static_cast<std::uint32_t>((prev_raw_ + grid) % modulus_);
    }
  }
  prev_ticks_ += d;
  prev_raw_ = raw;
  if (host_ns > 0) prev_host_ns_ = host_ns;
  contradicted_ = 0;
  const std::uint64_t lost = steps > 1 ? steps - 1 : 0;
  return {Kind::kForward, prev_ticks_, static_cast<std::uint32_t>(std::min<std::uint64_t>(lost, UINT32_MAX))};
}

TimestampUnwrapper::Result TimestampUnwrapper::classify(std::uint32_t raw, std::int64_t host_ns) {
  if (!have_prev_) {
    // A stream may open on any value, zero included: nothing precedes it to contradict it.
    have_prev_ = true;
    restart_ = false;
    prev_raw_ = raw;
    prev_ticks_ = raw;
    prev_host_ns_ = host_ns;
    contradicted_ = 0;
    first_ = raw;
    return {Kind::kFirst, raw, 0};
  }
  const std::uint64_t d = forward(raw);
  // The record keeps nothing of itself: the next one is measured from the last accepted.
  if (invalid_zero(raw, d)) return {Kind::kInvalidZero, prev_ticks_, 0};
  if (restart_) {
    // A restarted stream: the counter kept running (RTC) or was reset (Timer B); either way the
    // first sample opens a new run without a loss claim.
    restart_ = false;
    prev_ticks_ += d == 0 ? std::max<std::uint64_t>(period_, 1) : d;
    prev_raw_ = raw;
    if (host_ns > 0) prev_host_ns_ = host_ns;
    return {Kind::kForward, prev_ticks_, 0};
  }
  if (d == 0) return {Kind::kDuplicate, prev_ticks_, 0};
  // A small step back is a late packet, not a wrap (shimmer3.md §2). It cannot be placed before
  // the samples already published, so it is dropped and counted.
  const std::uint64_t w = reorder_window();
  if (w != 0 && modulus_ - d <= w) return {Kind::kReordered, prev_ticks_, 0};
  if (contradicted(d, host_ns)) {
    if (++contradicted_ <= kMaxContradicted) return {Kind::kContradicted, prev_ticks_, 0};
    // The counter went back and stayed back: a new run, continuing the timeline by one period.
    contradicted_ = 0;
    prev_ticks_ += std::max<std::uint64_t>(period_, 1);
    prev_raw_ = raw;
    prev_host_ns_ = host_ns;
    return {Kind::kForward, prev_ticks_, 0};
  }
  const std::uint64_t steps = steps_of(d);
  // Less than half a period after the last sample: the firmware cannot have taken it; a repeat or
  // a damaged timestamp in the same sample slot.
  if (steps == 0) return {Kind::kDuplicate, prev_ticks_, 0};
  const std::uint64_t grid = steps * period_;
  const std::uint64_t off = grid > d ? grid - d : d - grid;
  if (verify_ && period_ != 0 && (steps != 1 || off > period_ / 4)) {
    held_ = true;
    held_raw_ = raw;
    held_d_ = d;
    held_host_ns_ = host_ns;
    return {Kind::kHeld, prev_ticks_ + d, static_cast<std::uint32_t>(std::min<std::uint64_t>(steps, UINT32_MAX))};
  }
  return accept(raw, d, host_ns);
}

// ---------------------------------------------------------------------------------------------
// Framing

void Framer::feed(std::span<const std::uint8_t> bytes, FrameHandler& handler) {
  while (!bytes.empty()) {
    const std::size_t n = std::min(bytes.size(), buffer_.size() - length_);
    std::memcpy(buffer_.data() + length_, bytes.data(), n);
    length_ += n;
    bytes = bytes.subspan(n);
    const std::size_t used = process(buffer_.data(), length_, handler);
    if (used == 0 && length_ == buffer_.size()) {
      // Cannot happen with frames shorter than the buffer; kept so no input can wedge the framer.
      reject(1);
      std::memmove(buffer_.data(), buffer_.data() + 1, length_ - 1);
      length_ -= 1;
      continue;
    }
    std::memmove(buffer_.data(), buffer_.data() + used, length_ - used);
    length_ -= used;
  }
}

bool Framer::valid_next(std::uint8_t byte, const FrameHandler& handler) const {
  // §6: a packet is only believed if the next byte starts the next packet (00) or an ack /
  // in-stream response (FF). Prefix-less in-stream responses (A3 00) and NACKs to a pending
  // command may also follow.
  if (byte == kDataPacket || byte == kAck) return true;
  if (byte == kInstreamResponse && !config_.instream_ack_prefix) return true;
  if (byte == kNack && handler.command_pending()) return true;
  return false;
}

bool Framer::frame_start(std::uint8_t byte, const FrameHandler& handler) const {
  if (byte == kDataPacket) return config_.packet_size != 0;
  if (byte == kAck || byte == kInstreamResponse) return true;
  // A NACK answers a command (§1.2): with none pending (or none known, in a raw stream) an FE is data.
  if (byte == kNack) return handler.command_pending();
  return false;
}

void Framer::reject(std::size_t count) {
  stats_.rejected_bytes += count;
}

void Framer::reset() {
  length_ = 0;
  resyncing_ = false;
  at_stream_start_ = true;
  have_last_ts_ = false;
}

void Framer::finish(FrameHandler& handler) {
  std::size_t used = 0;
  const std::uint8_t* p = buffer_.data();
  const std::size_t size = config_.packet_size;
  const std::size_t crc = static_cast<std::size_t>(config_.crc_bytes);
  // §6: what follows a packet without CRC is what vouches for it; at the end nothing does, so the
  // timestamps of the packets left must continue the sample grid of those before them.
  while (size != 0 && length_ - used >= size + crc && p[used] == kDataPacket) {
    const std::uint8_t* q = p + used;
    bool ok = false;
    std::uint32_t ts = q[1] | (q[2] << 8);
    if (config_.timestamp_bytes == 3) ts |= static_cast<std::uint32_t>(q[3]) << 16;
    if (crc != 0) {
      ok = crc_matches({q, size}, {q + size, crc});
      if (!ok) ++stats_.bad_checksum;
    } else if (have_last_ts_ && config_.period_ticks != 0) {
      const std::uint64_t modulus = config_.timestamp_bytes == 2 ? (1u << 16) : (1u << 24);
      const std::uint64_t d = (static_cast<std::uint64_t>(ts) + modulus - last_ts_) % modulus;
      const std::uint64_t period = config_.period_ticks;
      const std::uint64_t steps = (d + period / 2) / period;
      const std::uint64_t grid = steps * period;
      ok = steps >= 1 && steps <= 64 && (grid > d ? grid - d : d - grid) <= 2;
    } else {
      ok = !have_last_ts_ && !resyncing_;  // the only packet of its run: nothing contradicts it
    }
    if (!ok) break;
    ++stats_.frames;
    ++stats_.data_frames;
    handler.on_data({q, size});
    used += size + crc;
    last_ts_ = ts;
    have_last_ts_ = true;
  }
  const int ack_mode = config_.ack_crc_bytes >= 0 ? config_.ack_crc_bytes : config_.crc_bytes;
  const std::size_t ack_size = 1 + static_cast<std::size_t>(ack_mode);
  if (length_ - used == ack_size && p[used] == kAck && (handler.command_pending() || handler.passive())) {
    // The ack of the last command with nothing after it: STOP_STREAMING's, which BtStream appends to
    // its last packet (§6); in a raw stream, the ack of a command the recording did not keep.
    std::size_t n = 0;
    if (try_plain(p + used, ack_size, false, false, handler, n) == Outcome::kAccepted) {
      ++stats_.frames;
      used += n;
    }
  }
  if (length_ > used) {
    if (!resyncing_) ++stats_.resyncs;
    reject(length_ - used);
  }
  length_ = 0;
  resyncing_ = false;
}

Framer::Outcome Framer::check_alignment(const std::uint8_t* p, std::size_t avail, const FrameHandler& handler) {
  const std::size_t size = config_.packet_size;
  const int ts_bytes = config_.timestamp_bytes;
  const std::uint64_t modulus = ts_bytes == 2 ? (1u << 16) : (1u << 24);
  const std::uint64_t period = config_.period_ticks;
  const auto read_ts = [ts_bytes](const std::uint8_t* q) {
    std::uint32_t ts = q[0] | (q[1] << 8);
    if (ts_bytes == 3) ts |= static_cast<std::uint32_t>(q[2]) << 16;
    return ts;
  };
  const auto forward = [modulus](std::uint32_t to, std::uint32_t from) {
    return (static_cast<std::uint64_t>(to) + modulus - from) % modulus;
  };
  // The firmware's timestamps sit on the sample grid to within the ISR latency (a tick or two).
  constexpr std::uint64_t kTolerance = 2;
  const auto one_period = [&](std::uint64_t d) { return d + kTolerance >= period && d <= period + kTolerance; };
  // Whole sample periods later, a gap of lost packets included.
  const auto on_grid = [&](std::uint64_t d) {
    const std::uint64_t steps = (d + period / 2) / period;
    const std::uint64_t grid = steps * period;
    return steps >= 1 && steps <= 64 && (grid > d ? grid - d : d - grid) <= kTolerance;
  };
  // The data packet that follows the one at `from`, past one ack and one in-stream response (§1.2).
  const auto next_packet = [&](std::size_t from, std::size_t& at, std::uint32_t& next_ts) {
    at = from;
    if (avail < at + 1) return Outcome::kNeedMore;
    if (p[at] == kAck) {
      if (avail < at + 2) return Outcome::kNeedMore;
      at += 1;
    }
    if (p[at] == kInstreamResponse) {
      if (avail < at + 2) return Outcome::kNeedMore;
      const std::optional<std::size_t> length = instream_payload_length(p[at + 1], {p + at + 2, avail - at - 2});
      if (!length) return Outcome::kNeedMore;
      if (*length == kUnknownLength) return Outcome::kReject;
      at += 2 + *length;
    }
    if (avail < at + 1 + static_cast<std::size_t>(ts_bytes)) return Outcome::kNeedMore;
    if (p[at] != kDataPacket) return Outcome::kReject;
    next_ts = read_ts(p + at + 1);
    return Outcome::kAccepted;
  };
  const std::uint32_t ts = read_ts(p + 1);
  const bool grid = have_last_ts_ && one_period(forward(ts, last_ts_));
  // On the grid and followed by the ack a sent command awaits (STOP_STREAMING's, which BtStream
  // appends to its last packet, §6): the packet's end is where the ack says it is.
  if (grid && avail > size && p[size] == kAck && handler.newest_pending_is_ack_only()) {
    last_ts_ = ts;
    return Outcome::kAccepted;
  }
  std::size_t at = 0;
  std::uint32_t next = 0;
  if (const Outcome o = next_packet(size, at, next); o != Outcome::kAccepted) return o;
  if (grid) {
    // On the grid. Its bytes are believed only if the packets after it start where it ends: near
    // the Bluetooth bandwidth limit bytes go missing inside packets (Shimmer-C-API issue #17,
    // shimmer3.md §6), and a packet short of a byte ends inside the next one, whose timestamp then
    // reads as garbage, as does everything after it. One of the next three must sit whole sample
    // periods after this one: a damaged timestamp (an invalid zero, a flipped bit) spoils one of
    // them, a short packet all.
    // The k-th packet after it is at most k + 8 periods on (more lost packets are not looked for: a
    // shifted read of data bytes lands on a wide grid too easily), and at least one (a record
    // stamped 0, or a duplicate, occupies no slot).
    std::uint32_t candidate = next;
    for (std::uint64_t look = 0;; ++look) {
      const std::uint64_t d = forward(candidate, ts);
      const std::uint64_t steps = (d + period / 2) / period;
      if (on_grid(d) && steps <= look + 9) {
        last_ts_ = ts;
        return Outcome::kAccepted;
      }
      if (look == 2) return Outcome::kReject;
      if (const Outcome o = next_packet(at + size, at, candidate); o != Outcome::kAccepted) return o;
    }
  }
  // An odd step: a gap, a restart, a damaged timestamp, or a misaligned candidate. A new run is
  // believed only if the very next packet is one period on: misaligned candidates read data bytes
  // as timestamps, and structured data (a byte counting up) easily lands on a coarser grid.
  if (one_period(forward(next, ts))) {
    last_ts_ = ts;  // a new run starts here (after a gap, or the first packet)
    have_last_ts_ = true;
    return Outcome::kAccepted;
  }
  if (have_last_ts_) {
    // The next packet is back on the old grid within the reorder window: this one is aligned but
    // its timestamp is odd (duplicate, invalid zero, flipped bit); the session decides what it is.
    const std::uint64_t d = forward(next, last_ts_);
    const std::uint64_t off = d % period;
    if (d > 0 && d <= 64 * period + kTolerance && (off <= kTolerance || period - off <= kTolerance))
      return Outcome::kAccepted;
  }
  return Outcome::kReject;
}

std::size_t Framer::process(const std::uint8_t* data, std::size_t length, FrameHandler& handler) {
  std::size_t pos = 0;
  while (pos < length) {
    const std::uint8_t* p = data + pos;
    const std::size_t avail = length - pos;
    std::size_t used = 0;
    Outcome outcome = Outcome::kReject;
    switch (*p) {
      case kDataPacket:
        if (config_.packet_size != 0) outcome = try_data(p, avail, handler, used);
        break;
      case kAck:
        outcome = try_ff(p, avail, handler, used);
        break;
      case kInstreamResponse:
        outcome = try_instream(p, avail, false, handler, used);
        break;
      case kNack:
        if (handler.command_pending()) outcome = try_plain(p, avail, true, false, handler, used);
        break;
      case rsp::kInquiry:
        // A raw stream may start with the inquiry response without its ack (DESIGN.md §4).
        if (at_stream_start_ && handler.passive()) outcome = try_response(p, avail, false, true, handler, used);
        break;
      default:
        break;
    }
    if (outcome == Outcome::kNeedMore) break;
    at_stream_start_ = false;
    if (outcome == Outcome::kAccepted) {
      ++stats_.frames;
      resyncing_ = false;
      pos += used;
      continue;
    }
    if (!resyncing_) {
      ++stats_.resyncs;
      resyncing_ = true;
    }
    std::size_t skip = 1;
    while (pos + skip < length && !frame_start(data[pos + skip], handler)) ++skip;
    reject(skip);
    pos += skip;
  }
  return pos;
}

Framer::Outcome Framer::learn_crc(const std::uint8_t* start, std::size_t covered, std::size_t avail,
                                  FrameHandler& handler) {
  // A raw stream recorded after the host enabled CRC (gaitd's driver asks LogAndStream ≥ 0.13.7 for
  // 2 bytes, §1.2) but without the host's bytes: the frames are 2 bytes longer than expected. Only
  // at the stream's head and only the 2-byte mode, where a false match (2⁻¹⁶, and the next byte a
  // frame start) cannot happen by chance in practice; a wrong mode would lose the rest of the stream.
  if (!passive_handshake(handler) || config_.crc_bytes != 0) return Outcome::kReject;
  if (avail < covered + 3) return Outcome::kNeedMore;
  if (!crc_matches({start, covered}, {start + covered, 2}) || !valid_next(start[covered + 2], handler))
    return Outcome::kReject;
  config_.crc_bytes = 2;
  handler.on_crc_learned(2);
  return Outcome::kAccepted;
}

Framer::Outcome Framer::try_data(const std::uint8_t* p, std::size_t avail, FrameHandler& handler, std::size_t& used) {
  const std::size_t size = config_.packet_size;
  if (avail < size + static_cast<std::size_t>(config_.crc_bytes) + 1) return Outcome::kNeedMore;
  if (!valid_next(p[size + static_cast<std::size_t>(config_.crc_bytes)], handler)) {
    if (const Outcome learned = learn_crc(p, size, avail, handler); learned != Outcome::kAccepted) return learned;
  }
  const std::size_t crc = static_cast<std::size_t>(config_.crc_bytes);
  if (crc != 0 && !crc_matches({p, size}, {p + size, crc})) {
    ++stats_.bad_checksum;
    return Outcome::kReject;
  }
  if (crc == 0 && config_.verify_alignment && config_.period_ticks != 0) {
    const Outcome aligned = check_alignment(p, avail, handler);
    if (aligned != Outcome::kAccepted) return aligned;
  }
  ++stats_.data_frames;
  handler.on_data({p, size});
  used = size + crc;
  return Outcome::kAccepted;
}

Framer::Outcome Framer::try_plain(const std::uint8_t* p, std::size_t avail, bool nack, bool validate_next,
                                  FrameHandler& handler, std::size_t& used) {
  const int mode = (!nack && config_.ack_crc_bytes >= 0) ? config_.ack_crc_bytes : config_.crc_bytes;
  const std::size_t crc = static_cast<std::size_t>(mode);
  if (avail < 1 + crc + (validate_next ? 1 : 0)) return Outcome::kNeedMore;
  if (validate_next && !valid_next(p[1 + crc], handler)) return Outcome::kReject;
  if (crc != 0 && !crc_matches({p, 1}, {p + 1, crc})) {
    ++stats_.bad_checksum;
    return Outcome::kReject;
  }
  if (nack)
    handler.on_nack();
  else
    handler.on_ack();
  used = 1 + crc;
  return Outcome::kAccepted;
}

Framer::Outcome Framer::try_response(const std::uint8_t* p, std::size_t avail, bool acked, bool validate_next,
                                     FrameHandler& handler, std::size_t& used) {
  const std::uint8_t opcode = p[0];
  const std::optional<std::size_t> length =
      response_payload_length(opcode, {p + 1, avail - 1}, config_.hw_id, config_.fw_id);
  if (!length) return Outcome::kNeedMore;
  if (*length == kUnknownLength) return Outcome::kReject;
  if (avail < 1 + *length + static_cast<std::size_t>(config_.crc_bytes) + (validate_next ? 1 : 0))
    return Outcome::kNeedMore;
  if (validate_next && !valid_next(p[1 + *length + static_cast<std::size_t>(config_.crc_bytes)], handler)) {
    const std::uint8_t* start = acked ? p - 1 : p;
    const std::size_t covered = 1 + *length + (acked ? 1u : 0u);
    if (const Outcome learned = learn_crc(start, covered, avail + (acked ? 1u : 0u), handler);
        learned != Outcome::kAccepted)
      return learned;
  }
  const std::size_t crc = static_cast<std::size_t>(config_.crc_bytes);
  if (crc != 0) {
    // The CRC covers the whole write, from the FF ack on (§1.2; CS simulator inquiry vector).
    const std::uint8_t* start = acked ? p - 1 : p;
    if (!crc_matches({start, 1 + *length + (acked ? 1u : 0u)}, {p + 1 + *length, crc})) {
      ++stats_.bad_checksum;
      return Outcome::kReject;
    }
  }
  handler.on_response(opcode, {p + 1, *length}, acked);
  used = 1 + *length + crc;
  return Outcome::kAccepted;
}

Framer::Outcome Framer::try_instream(const std::uint8_t* p, std::size_t avail, bool acked, FrameHandler& handler,
                                     std::size_t& used) {
  if (avail < 2) return Outcome::kNeedMore;
  const std::optional<std::size_t> length = instream_payload_length(p[1], {p + 2, avail - 2});
  if (!length) return Outcome::kNeedMore;
  if (*length == kUnknownLength) return Outcome::kReject;
  const std::size_t crc = static_cast<std::size_t>(config_.crc_bytes);
  // Without an ack prefix and without a CRC, only the next byte can vouch for the frame.
  const bool validate_next = !acked && crc == 0;
  if (avail < 2 + *length + crc + (validate_next ? 1 : 0)) return Outcome::kNeedMore;
  if (validate_next && !valid_next(p[2 + *length], handler)) return Outcome::kReject;
  if (crc != 0) {
    const std::uint8_t* start = acked ? p - 1 : p;
    if (!crc_matches({start, 2 + *length + (acked ? 1u : 0u)}, {p + 2 + *length, crc})) {
      ++stats_.bad_checksum;
      return Outcome::kReject;
    }
  }
  handler.on_instream(p[1], {p + 2, *length}, acked);
  used = 2 + *length + crc;
  return Outcome::kAccepted;
}

Framer::Outcome Framer::try_ff(const std::uint8_t* p, std::size_t avail, FrameHandler& handler, std::size_t& used) {
  // A stream whose host side is unknown: responses are read until the data begins; after that only
  // acks and in-stream responses, as the JAVA API does while streaming (§6 "Commands during
  // streaming"). Otherwise an FF in a damaged stretch of data, read as a firmware-version or an
  // inquiry response, would reconfigure the decoder for good.
  const bool passive = passive_handshake(handler);
  const bool ack_first = !passive && handler.newest_pending_is_ack_only();
  const int ack_mode = config_.ack_crc_bytes >= 0 ? config_.ack_crc_bytes : config_.crc_bytes;
  if (avail < 2) {
    // A lone FF at the end of what arrived: the ack of the command just sent, if that command
    // has no response; otherwise wait for the byte that tells what follows.
    if (ack_mode == 0 && ack_first) {
      handler.on_ack();
      used = 1;
      return Outcome::kAccepted;
    }
    return Outcome::kNeedMore;
  }
  // Several readings of an FF may be tried; a rejected FF counts as one bad checksum at most.
  const std::uint64_t bad_before = stats_.bad_checksum;
  const auto finish = [&](Outcome outcome) {
    if (outcome == Outcome::kReject)
      stats_.bad_checksum = bad_before + (stats_.bad_checksum > bad_before ? 1 : 0);
    else
      stats_.bad_checksum = bad_before;
    return outcome;
  };
  if (ack_first && ack_mode != 0) {
    const Outcome plain = try_plain(p, avail, false, false, handler, used);
    if (plain != Outcome::kReject) return finish(plain);
  }
  const std::uint8_t next = p[1];
  if (next == kInstreamResponse) {
    std::size_t inner = 0;
    const Outcome outcome = try_instream(p + 1, avail - 1, true, handler, inner);
    if (outcome == Outcome::kAccepted) used = 1 + inner;
    if (outcome != Outcome::kReject) return finish(outcome);
  } else if (is_response_opcode(next) && (passive || handler.response_pending(next))) {
    std::size_t inner = 0;
    const Outcome outcome = try_response(p + 1, avail - 1, true, passive, handler, inner);
    if (outcome == Outcome::kAccepted) used = 1 + inner;
    if (outcome != Outcome::kReject) return finish(outcome);
  }
  return finish(try_plain(p, avail, false, false, handler, used));
}

}  // namespace gaitd::drivers::shimmer3
