#include "drivers/shimmer3/session.hpp"

#include "drivers/shimmer3/hints.hpp"

#include <algorithm>
#include <array>
#include <numbers>
#include <cctype>
#include <cstdio>
#include <stdexcept>

#include "core/types.hpp"
#include "drivers/shimmer3/hints.hpp"
#include "drivers/shimmer3/sdlog.hpp"

namespace gaitd::drivers::shimmer3 {

namespace {

constexpr double kG = core::kStandardGravity;
// Table 3 of the seed paper (tests/data/paper/table3_sensors.csv): LS = KXRB5-2042, WR = LSM303DLHC.
constexpr double kLsNoiseDensity = 45e-6 * kG;   // (m/s²)/√Hz
constexpr double kWrNoiseDensity = 220e-6 * kG;  // (m/s²)/√Hz
constexpr double kTable3BandwidthHz = 200.0;

// An Xbus frame header of a data or configuration message (xbus.md §1): FA FF 36 / 32 / 0D.
bool looks_like_xbus(std::span<const std::uint8_t> head) {
  for (std::size_t i = 0; i + 2 < head.size(); ++i)
    if (head[i] == 0xFA && head[i + 1] == 0xFF && (head[i + 2] == 0x36 || head[i + 2] == 0x32 || head[i + 2] == 0x0D))
      return true;
  return false;
}

std::string hex4(std::uint16_t value) {
  char buffer[8];
  std::snprintf(buffer, sizeof buffer, "%04X", value);
  return buffer;
}

}  // namespace

std::string device_id_from_mac(std::span<const std::uint8_t, 6> mac) {
  return "shimmer3-" + hex4(static_cast<std::uint16_t>((mac[4] << 8) | mac[5]));
}

std::string device_id_from_source(const std::string& source) {
  // A MAC (12 hex digits, optionally colon-separated) anywhere in the name wins.
  std::string run;
  std::string mac_tail;
  auto is_hex = [](char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f') || (c >= 'A' && c <= 'F'); };
  for (std::size_t i = 0; i <= source.size(); ++i) {
    const char c = i < source.size() ? source[i] : '\0';
    if (is_hex(c)) {
      run.push_back(c);
      continue;
    }
    if (c == ':' && !run.empty() && run.size() % 2 == 0) continue;
    if (run.size() == 12) mac_tail = run.substr(8);
    run.clear();
  }
  if (!mac_tail.empty()) {
    for (char& c : mac_tail) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return "shimmer3-" + mac_tail;
  }
  std::uint32_t h = 2166136261u;  // FNV-1a
  for (unsigned char c : source) {
    h ^= c;
    h *= 16777619u;
  }
  return "shimmer3-" + hex4(static_cast<std::uint16_t>((h >> 16) ^ (h & 0xFFFF)));
}

Shimmer3Session::Shimmer3Session(SessionSink& sink, const SessionOptions& options) : sink_(sink), framer_(stats_) {
  Expected<Hints> hints = parse_hints(options);
  if (!hints) throw std::invalid_argument("shimmer3: " + hints.error().message);
  imu_ = hints->imu;
  forced_timestamp_bytes_ = hints->timestamp_bytes;
  override_cal_ = options.accel_calibration;
  host_clock_ = options.host_clock;
  source_ = options.source;
  info_.id = device_id_from_source(source_);
  info_.product = "Shimmer3";
  info_.hardware = imu_ == ImuGeneration::kLsm303ahtr ? "LSM303AHTR + KXTC9-2050" : "LSM303DLHC + KXRB5-2042";
  refresh_timestamps();
  if (!hints->inquiry.empty()) {
    Expected<Inquiry> inquiry = parse_inquiry_response(hints->inquiry);
    if (!inquiry) throw std::invalid_argument("shimmer3: --inquiry: " + inquiry.error().message);
    apply_inquiry(*inquiry);
    if (!layout_) throw std::invalid_argument("shimmer3: --inquiry: the channel list cannot be decoded");
  }
}

void Shimmer3Session::set_source(const std::string& source) {
  source_ = source;
  if (id_from_source_) set_id(device_id_from_source(source));
}

void Shimmer3Session::message(const std::string& text) {
  sink_.on_device_message(text);
}

void Shimmer3Session::new_link() {
  stats_.rejected_bytes += framer_.buffered();
  framer_.reset();
  framer_.config().crc_bytes = 0;
  framer_.config().ack_crc_bytes = -1;
  framer_.config().instream_ack_prefix = true;
  drop_pending_front(pending_count_, CommandStatus::kUnanswered);
  building_ = false;
  streaming_ = false;
  held_count_ = 0;
  unwrapper_.restart();
  refresh_timestamps();
}

int Shimmer3Session::timestamp_bytes() const {
  if (forced_timestamp_bytes_) return *forced_timestamp_bytes_;
  if (firmware_) return firmware_->timestamp_bytes();
  return 3;
}

// ---------------------------------------------------------------------------------------------
// Bytes in and out

void Shimmer3Session::on_bytes_in(std::span<const std::uint8_t> bytes, std::int64_t host_ns) {
  if (head_length_ < head_.size()) {
    const std::size_t n = std::min(bytes.size(), head_.size() - head_length_);
    std::copy_n(bytes.begin(), n, head_.begin() + static_cast<std::ptrdiff_t>(head_length_));
    head_length_ += n;
  }
  stats_.bytes += bytes.size();
  host_ns_ = host_ns;
  framer_.feed(bytes, *this);
}

void Shimmer3Session::finish(std::int64_t /*host_ns*/) {
  // The samples keep the host time of the read that brought their bytes.
  framer_.finish(*this);
  TimestampUnwrapper::Result released;
  if (unwrapper_.release_held(released)) {
    for (std::size_t i = 0; i < held_count_; ++i) emit(held_[i], seconds(released.ticks), released.lost);
  }
  held_count_ = 0;
}

Error Shimmer3Session::no_samples() const {
  if (stats_.bytes == 0) return make_error(Errc::kCorrupt, "the input is empty");
  const std::span<const std::uint8_t> head(head_.data(), head_length_);
  std::string hint;
  if (looks_like_sd_log(head))
    hint = " The input starts like a Shimmer3 SD-card file (a 256-byte header): use --driver shimmer3-sd.";
  else if (looks_like_xbus(head))
    hint = " The bytes look like an Xsens Xbus stream (FA FF ...): use --driver xsens-mti.";
  if (!layout_) {
    if (!inquiry_)
      return make_error(Errc::kInvalidArgument,
                        "no inquiry response in the stream and no --inquiry: the data-packet layout is unknown. Pass "
                        "--inquiry HEX, the device's reply to INQUIRY (0x01) as it sent it (FF 02 ...), or record "
                        "with gaitd, which keeps the handshake." +
                            hint);
    return make_error(Errc::kInvalidArgument, "the inquiry's channel list cannot be decoded (" + layout_problem_ +
                                                  "): check --inquiry and --imu." + hint);
  }
  char text[400];
  if (stats_.data_frames == 0) {
    std::snprintf(text, sizeof text,
                  "no %zu-byte data packet (00, a %d-byte timestamp, the inquiry's %zu channels%s) in %llu bytes "
                  "(%llu resyncs): --inquiry or --timestamp-bytes does not match the stream.",
                  layout_->size + static_cast<std::size_t>(crc_bytes()), layout_->timestamp_bytes,
                  inquiry_ ? inquiry_->channels.size() : std::size_t{0}, crc_bytes() != 0 ? ", CRC" : "",
                  static_cast<unsigned long long>(stats_.bytes), static_cast<unsigned long long>(stats_.resyncs));
    return make_error(Errc::kInvalidArgument, text + hint);
  }
  std::snprintf(
      text, sizeof text,
      "%llu data packets, none with a usable timestamp (%llu duplicates, %llu reordered, %llu stamped 0, "
      "%llu proved corrupt)",
      static_cast<unsigned long long>(stats_.data_frames), static_cast<unsigned long long>(ts_stats_.duplicates),
      static_cast<unsigned long long>(ts_stats_.reordered), static_cast<unsigned long long>(ts_stats_.invalid_zero),
      static_cast<unsigned long long>(ts_stats_.corrupt));
  return make_error(Errc::kCorrupt, text);
}

void Shimmer3Session::on_bytes_out(std::span<const std::uint8_t> bytes) {
  host_spoke_ = true;
  const std::uint16_t fw_id = firmware_ ? firmware_->id : kFwLogAndStream;
  for (std::uint8_t b : bytes) {
    if (!building_) {
      const CommandShape shape = command_shape(b, fw_id);
      building_ = true;
      building_cmd_ = Pending{};
      building_cmd_.opcode = b;
      building_have_ = 0;
      building_fixed_ = shape.fixed_args;
      building_need_ = shape.fixed_args;
      building_length_index_ = shape.length_index;
    } else {
      if (building_have_ < building_cmd_.args.size()) building_cmd_.args[building_have_] = b;
      ++building_have_;
    }
    if (building_length_index_ >= 0 && building_have_ == static_cast<std::size_t>(building_length_index_) + 1) {
      // Variable part (SET name / exp id / ExG regs / infomem …): its length is one of the args (§1.1).
      building_need_ = building_fixed_ + building_cmd_.args[static_cast<std::size_t>(building_length_index_)];
      building_length_index_ = -1;
    }
    if (building_length_index_ < 0 && building_have_ == building_need_) {
      building_ = false;
      command_sent(building_cmd_);
    }
  }
}

void Shimmer3Session::command_sent(const Pending& command) {
  const std::uint64_t seq = ++sent_seq_;
  const CommandShape shape = command_shape(command.opcode);
  // Unknown opcodes and the new DUMMY_COMMAND (0xB5) get no reply at all (§1.1, §1.3 0x96 row).
  if (!shape.known || command.opcode == 0xB5) {
    results_[seq % results_.size()] = {seq, CommandStatus::kUnknown};
    return;
  }
  if (pending_count_ == pending_.size()) drop_pending_front(1, CommandStatus::kUnanswered);
  Pending entry = command;
  entry.seq = seq;
  entry.response = expected_response(command.opcode);
  pending_at(pending_count_) = entry;
  ++pending_count_;
  if (command.opcode == op::kSetCrc) framer_.config().ack_crc_bytes = command.args[0] <= 2 ? command.args[0] : 0;
}

void Shimmer3Session::drop_pending_front(std::size_t count, CommandStatus status) {
  for (std::size_t i = 0; i < count && pending_count_ > 0; ++i) {
    const Pending& front = pending_at(0);
    results_[front.seq % results_.size()] = {front.seq, status};
    if (status == CommandStatus::kUnanswered) ++unanswered_;
    if (front.opcode == op::kSetCrc) framer_.config().ack_crc_bytes = -1;
    pending_head_ = (pending_head_ + 1) % pending_.size();
    --pending_count_;
  }
}

CommandStatus Shimmer3Session::command_status(std::uint64_t seq) const {
  if (seq == 0 || seq > sent_seq_) return CommandStatus::kUnknown;
  const auto& slot = results_[seq % results_.size()];
  if (slot.first == seq) return slot.second;
  for (std::size_t i = 0; i < pending_count_; ++i)
    if (pending_at(i).seq == seq) return CommandStatus::kPending;
  return CommandStatus::kUnknown;
}

bool Shimmer3Session::response_pending(std::uint8_t opcode) const {
  for (std::size_t i = 0; i < pending_count_; ++i) {
    const Pending& p = pending_at(i);
    if (p.response.type == ResponseKind::kResponse && p.response.opcode == opcode) return true;
  }
  return false;
}

bool Shimmer3Session::newest_pending_is_ack_only() const {
  return pending_count_ != 0 && pending_at(pending_count_ - 1).response.type == ResponseKind::kAckOnly;
}

// ---------------------------------------------------------------------------------------------
// Frames

void Shimmer3Session::on_ack() {
  if (!host_spoke_) return;  // a raw stream: the commands are not known
  for (std::size_t i = 0; i < pending_count_; ++i) {
    if (pending_at(i).response.type != ResponseKind::kAckOnly) continue;
    // The device answers in order: commands before this one went unanswered (lost on the link,
    // or unknown to this firmware).
    drop_pending_front(i, CommandStatus::kUnanswered);
    const Pending command = pending_at(0);
    drop_pending_front(1, CommandStatus::kAcked);
    apply_ack(command);
    return;
  }
  ++stats_.unknown;  // an ack nobody asked for
}

void Shimmer3Session::on_nack() {
  ++stats_.device_errors;
  if (pending_count_ == 0) {
    message("device sent NACK (0xFE)");
    return;
  }
  const Pending command = pending_at(0);
  drop_pending_front(1, CommandStatus::kNacked);
  // Current firmware refuses config commands while sensing and commands the hardware lacks (§1.2).
  message(std::string("device refused ") + command_name(command.opcode) + " (" + hex_byte(command.opcode) +
          ") with NACK");
}

void Shimmer3Session::on_response(std::uint8_t opcode, std::span<const std::uint8_t> payload, bool /*acked*/) {
  Pending request;
  bool have_request = false;
  for (std::size_t i = 0; i < pending_count_; ++i) {
    const Pending& p = pending_at(i);
    if (p.response.type == ResponseKind::kResponse && p.response.opcode == opcode) {
      drop_pending_front(i, CommandStatus::kUnanswered);
      request = pending_at(0);
      have_request = true;
      drop_pending_front(1, CommandStatus::kAnswered);
      break;
    }
  }
  switch (opcode) {
    case rsp::kInquiry: {
      Expected<Inquiry> inquiry = parse_inquiry(payload, hw_id_.value_or(kHwShimmer3));
      if (!inquiry) {
        ++stats_.bad_length;
        message("bad inquiry response: " + inquiry.error().message);
        return;
      }
      apply_inquiry(*inquiry);
      return;
    }
    case rsp::kSamplingRate: {
      const auto ticks = static_cast<std::uint16_t>(payload[0] | (payload[1] << 8));
      if (ticks != 0 && ticks != sampling_ticks_) {
        sampling_ticks_ = ticks;
        refresh_timestamps();
        mark_dirty();
      }
      return;
    }
    case rsp::kShimmerVersion: {
      hw_id_ = payload[0];
      framer_.config().hw_id = payload[0];
      if (payload[0] == kHwShimmer3)
        info_.product = "Shimmer3";
      else if (payload[0] == kHwShimmer3R)
        info_.product = "Shimmer3R";
      else
        info_.product = "Shimmer hardware " + std::to_string(payload[0]);
      if (payload[0] == kHwShimmer3R && imu_ != ImuGeneration::kLsm303ahtr) {
        imu_ = ImuGeneration::kLsm303ahtr;
        rebuild_layout();
      }
      mark_dirty();
      sink_.on_device_info(info_);
      return;
    }
    case rsp::kFwVersion: {
      FirmwareVersion fw;
      fw.id = static_cast<std::uint16_t>(payload[0] | (payload[1] << 8));
      fw.major = static_cast<std::uint16_t>(payload[2] | (payload[3] << 8));
      fw.minor = payload[4];
      fw.internal = payload[5];
      set_firmware(fw);
      return;
    }
    case rsp::kDaughterCardId: {
      const std::size_t len = payload[0];
      if (len < 3) return;  // a shorter read carries no revision
      set_daughter_card(payload[1], payload[2], payload[3]);
      sink_.on_device_info(info_);
      return;
    }
    case rsp::kWrAccelRange:
      wr_range_code_ = payload[0] & 3;
      mark_dirty();
      return;
    case rsp::kMagGain:
      mag_gain_code_ = payload[0];
      mark_dirty();
      return;
    case rsp::kGyroRange:
      gyro_range_code_ = payload[0] & 3;
      mark_dirty();
      return;
    case rsp::kConfigBytes:
      wr_range_code_ = (payload[0] >> 2) & 3;
      mag_gain_code_ = (payload[2] >> 5) & 7;
      gyro_range_code_ = payload[2] & 3;
      mark_dirty();
      return;
    case rsp::kLnAccelCal:
      apply_calibration(CalSensor::kLnAccel, payload);
      return;
    case rsp::kGyroCal:
      apply_calibration(CalSensor::kGyro, payload);
      return;
    case rsp::kMagCal:
      apply_calibration(CalSensor::kMag, payload);
      return;
    case rsp::kWrAccelCal:
      apply_calibration(CalSensor::kWrAccel, payload);
      return;
    case rsp::kAllCalibration:
      // 0x2D: LN accel, gyro, mag, WR accel, 21 bytes each (§1.3).
      apply_calibration(CalSensor::kLnAccel, payload.subspan(0, kCalBlockSize));
      apply_calibration(CalSensor::kGyro, payload.subspan(21, kCalBlockSize));
      apply_calibration(CalSensor::kMag, payload.subspan(42, kCalBlockSize));
      apply_calibration(CalSensor::kWrAccel, payload.subspan(63, kCalBlockSize));
      return;
    case rsp::kInfomem: {
      if (!have_request) return;  // a raw stream: the offset of the read is unknown
      const std::size_t len = payload[0];
      const std::size_t offset = request.args[1] | (request.args[2] << 8);
      if (offset > kInfomemMacOffset || offset + len < kInfomemMacOffset + kInfomemMacLength) return;
      const std::span<const std::uint8_t> mac = payload.subspan(1 + kInfomemMacOffset - offset, 6);
      const bool blank = std::all_of(mac.begin(), mac.end(), [](std::uint8_t b) { return b == 0xFF; }) ||
                         std::all_of(mac.begin(), mac.end(), [](std::uint8_t b) { return b == 0x00; });
      if (blank) return;
      mac_known_ = true;
      id_from_source_ = false;
      set_id(device_id_from_mac(mac.first<6>()));
      return;
    }
    default:
      return;  // well-formed, nothing to learn
  }
}

void Shimmer3Session::on_instream(std::uint8_t sub_opcode, std::span<const std::uint8_t> payload, bool /*acked*/) {
  for (std::size_t i = 0; i < pending_count_; ++i) {
    const Pending& p = pending_at(i);
    if (p.response.type == ResponseKind::kInstream && p.response.opcode == sub_opcode) {
      drop_pending_front(i, CommandStatus::kUnanswered);
      drop_pending_front(1, CommandStatus::kAnswered);
      break;
    }
  }
  // Unsolicited FF 8A 71 <status> on dock/undock is normal on LogAndStream (§6); nothing else to do.
  if (sub_opcode == rsp::kInstreamStatus) status_byte_ = payload[0];
}

void Shimmer3Session::on_crc_learned(int crc_bytes) {
  refresh_timestamps();  // a CRC vouches for the timestamps now
  message("the stream carries a " + std::to_string(crc_bytes) + "-byte CRC (§1.2): decoding with it");
}

void Shimmer3Session::apply_ack(const Pending& command) {
  const auto& a = command.args;
  switch (command.opcode) {
    case op::kSetSamplingRate: {
      const auto ticks = static_cast<std::uint16_t>(a[0] | (a[1] << 8));
      if (ticks != 0) sampling_ticks_ = ticks;
      refresh_timestamps();
      // BtStream / LogAndStream restart sensing on a config change while streaming (§6).
      if (streaming_) {
        unwrapper_.restart();
        framer_.forget_timeline();
      }
      mark_dirty();
      return;
    }
    case op::kSetSensors:
    case op::kResetToDefaultConfig:
      // The packet layout changes; only a new INQUIRY tells it (§6 "Commands during streaming").
      inquiry_.reset();
      rebuild_layout();
      if (command.opcode == op::kResetToDefaultConfig) {
        wr_range_code_.reset();
        gyro_range_code_.reset();
        mag_gain_code_.reset();
      }
      if (streaming_) {
        unwrapper_.restart();
        framer_.forget_timeline();
      }
      mark_dirty();
      return;
    case op::kSetWrAccelRange:
      wr_range_code_ = a[0] & 3;
      mark_dirty();
      return;
    case op::kSetMagGain:
      mag_gain_code_ = a[0];
      mark_dirty();
      return;
    case op::kSetGyroRange:
      gyro_range_code_ = a[0] & 3;
      mark_dirty();
      return;
    case op::kSetConfigBytes:
      wr_range_code_ = (a[0] >> 2) & 3;
      mag_gain_code_ = (a[2] >> 5) & 7;
      gyro_range_code_ = a[2] & 3;
      mark_dirty();
      return;
    case op::kSetLnAccelCal:
      apply_calibration(CalSensor::kLnAccel, {a.data(), kCalBlockSize});
      return;
    case op::kSetGyroCal:
      apply_calibration(CalSensor::kGyro, {a.data(), kCalBlockSize});
      return;
    case op::kSetMagCal:
      apply_calibration(CalSensor::kMag, {a.data(), kCalBlockSize});
      return;
    case op::kSetWrAccelCal:
      apply_calibration(CalSensor::kWrAccel, {a.data(), kCalBlockSize});
      return;
    case op::kResetCalibration:
      // 0x5B sets all 84 calibration bytes to 0xFF: uncalibrated, defaults apply (§1.3, §5.2).
      for (DeviceCal& cal : device_cal_) cal = DeviceCal{std::nullopt, -2, true};
      mark_dirty();
      return;
    case op::kStartStreaming:
      streaming_ = true;
      unwrapper_.restart();
      framer_.forget_timeline();
      return;
    case op::kStopStreaming:
      streaming_ = false;
      return;
    case op::kSetCrc:
      framer_.config().crc_bytes = a[0] <= 2 ? a[0] : 0;
      framer_.config().ack_crc_bytes = -1;
      refresh_timestamps();
      return;
    case op::kSetInstreamAckPrefix:
      framer_.config().instream_ack_prefix = a[0] != 0;
      return;
    default:
      return;
  }
}

int Shimmer3Session::current_range(CalSensor sensor) const {
  switch (sensor) {
    case CalSensor::kLnAccel:
      return 0;
    case CalSensor::kWrAccel:
      return wr_range_code_.value_or(0);  // FW default config byte0 0x50: ±2 g
    case CalSensor::kGyro:
      return gyro_range_code_.value_or(1);  // ±500 dps is the FW default (§1.3)
    case CalSensor::kMag:
      return imu_ == ImuGeneration::kLsm303ahtr ? 0 : mag_gain_code_.value_or(1);
  }
  return 0;
}

void Shimmer3Session::apply_calibration(CalSensor sensor, std::span<const std::uint8_t> bytes) {
  DeviceCal& slot = device_cal_[static_cast<std::size_t>(sensor)];
  slot.read = true;
  // LogAndStream answers with the block of the configured range (§5.2); until that range is known
  // the block waits for the next inquiry to tell it.
  const bool range_known = sensor == CalSensor::kLnAccel || (sensor == CalSensor::kWrAccel && wr_range_code_) ||
                           (sensor == CalSensor::kGyro && gyro_range_code_) ||
                           (sensor == CalSensor::kMag && (mag_gain_code_ || imu_ == ImuGeneration::kLsm303ahtr));
  slot.range = range_known ? current_range(sensor) : -1;
  slot.cal.reset();
  const std::optional<CalBlock> block = parse_cal_block(bytes.first<kCalBlockSize>());
  if (block) {
    Expected<core::IntrinsicCalibration> cal = to_intrinsic(*block, sensor);
    if (cal) {
      slot.cal = *cal;
    } else {
      ++stats_.bad_length;
      message("calibration block ignored, defaults used: " + cal.error().message);
    }
  }
  mark_dirty();
}

core::IntrinsicCalibration Shimmer3Session::effective_cal(CalSensor sensor) const {
  const int range = current_range(sensor);
  const DeviceCal& slot = device_cal_[static_cast<std::size_t>(sensor)];
  if (slot.read && slot.cal && (sensor == CalSensor::kLnAccel || slot.range == range)) return *slot.cal;
  return default_calibration(sensor, imu_, static_cast<std::uint8_t>(range));
}

void Shimmer3Session::apply_inquiry(const Inquiry& inquiry) {
  inquiry_ = inquiry;
  sampling_ticks_ = inquiry.sampling_ticks;
  // Config setup bytes (§1.3): byte0 bits 3–2 WR range, byte2 bits 7–5 mag gain, bits 1–0 gyro range.
  wr_range_code_ = (inquiry.config[0] >> 2) & 3;
  mag_gain_code_ = (inquiry.config[2] >> 5) & 7;
  gyro_range_code_ = inquiry.config[2] & 3;
  for (std::size_t i = 0; i < device_cal_.size(); ++i)
    if (device_cal_[i].range == -1) device_cal_[i].range = current_range(static_cast<CalSensor>(i));
  rebuild_layout();
  refresh_timestamps();
  mark_dirty();
  publish();
}

void Shimmer3Session::set_daughter_card(std::uint8_t board, std::uint8_t rev, std::uint8_t special) {
  const bool new_imu = daughter_card_has_new_imu(board, rev, special, hw_id_.value_or(kHwShimmer3));
  imu_detected_ = true;
  const ImuGeneration imu = new_imu ? ImuGeneration::kLsm303ahtr : ImuGeneration::kLsm303dlhc;
  char card[48];
  std::snprintf(card, sizeof card, "SR%u-%u-%u", board, rev, special);
  info_.hardware = std::string(card) + (new_imu ? ": LSM303AHTR + KXTC9-2050" : ": LSM303DLHC + KXRB5-2042");
  if (imu != imu_) {
    imu_ = imu;
    rebuild_layout();
  }
  mark_dirty();
}

void Shimmer3Session::load_stored_configuration(const StoredConfiguration& stored) {
  stored_ = true;
  record_header_bytes_ = 0;  // a stored record has no 0x00 packet-type byte (shimmer3.md §10)
  hw_id_ = stored.hw_id;
  info_.product = stored.hw_id == kHwShimmer3R ? "Shimmer3R" : "Shimmer3";
  firmware_ = stored.firmware;
  framer_.config().fw_id = stored.firmware.id;
  info_.firmware = stored.firmware.name();
  if (stored.daughter_card)
    set_daughter_card((*stored.daughter_card)[0], (*stored.daughter_card)[1], (*stored.daughter_card)[2]);
  if (stored.mac) {
    const std::array<std::uint8_t, 6>& mac = *stored.mac;
    const bool blank = std::all_of(mac.begin(), mac.end(), [](std::uint8_t b) { return b == 0xFF; }) ||
                       std::all_of(mac.begin(), mac.end(), [](std::uint8_t b) { return b == 0x00; });
    if (!blank) {
      mac_known_ = true;
      id_from_source_ = false;
      info_.id = device_id_from_mac(std::span<const std::uint8_t, 6>(mac));
    }
  }
  // The ranges first (the calibration blocks belong to the configured ones, shimmer3.md §10), then
  // the blocks, then the layout: the streams are announced once, with the file's calibration.
  inquiry_ = stored.inquiry;
  sampling_ticks_ = stored.inquiry.sampling_ticks;
  wr_range_code_ = (stored.inquiry.config[0] >> 2) & 3;
  mag_gain_code_ = (stored.inquiry.config[2] >> 5) & 7;
  gyro_range_code_ = stored.inquiry.config[2] & 3;
  for (std::size_t i = 0; i < stored.calibration.size(); ++i)
    if (stored.calibration[i]) apply_calibration(static_cast<CalSensor>(i), *stored.calibration[i]);
  rebuild_layout();
  refresh_timestamps();
  mark_dirty();
  sink_.on_device_info(info_);
  publish();
}

void Shimmer3Session::on_stored_record(std::span<const std::uint8_t> record, std::int64_t host_ns) {
  host_ns_ = host_ns;
  stats_.bytes += record.size();
  ++stats_.frames;
  if (!layout_ || record.size() != layout_->size) return;
  ++stats_.data_frames;
  on_data(record);
}

void Shimmer3Session::set_firmware(const FirmwareVersion& firmware) {
  firmware_ = firmware;
  framer_.config().fw_id = firmware.id;
  info_.firmware = firmware.name();
  rebuild_layout();
  refresh_timestamps();
  mark_dirty();
  sink_.on_device_info(info_);
}

void Shimmer3Session::set_id(std::string id) {
  if (id == info_.id) return;
  info_.id = std::move(id);
  mark_dirty();
  sink_.on_device_info(info_);
}

void Shimmer3Session::rebuild_layout() {
  layout_.reset();
  framer_.config().packet_size = 0;
  if (!inquiry_) return;
  Expected<PacketLayout> layout =
      make_layout(inquiry_->channels, timestamp_bytes(), imu_ == ImuGeneration::kLsm303ahtr, record_header_bytes_);
  if (!layout) {
    ++stats_.bad_length;
    layout_problem_ = layout.error().message;
    message("inquiry layout not decodable: " + layout.error().message);
    return;
  }
  layout_ = *layout;
  framer_.config().packet_size = layout->size;
}

void Shimmer3Session::refresh_timestamps() {
  unwrapper_.configure(timestamp_bytes(), sampling_ticks_);
  // A CRC vouches for the timestamp; without one an odd step waits for the next packet. Stored
  // records were not framed out of a byte stream: nothing misaligned or flipped reaches them.
  unwrapper_.set_verify(framer_.config().crc_bytes == 0 && !stored_);
  FramerConfig& f = framer_.config();
  f.verify_alignment = true;
  f.timestamp_bytes = timestamp_bytes();
  f.period_ticks = sampling_ticks_;
}

void Shimmer3Session::publish() {
  dirty_ = false;
  if (!layout_) return;
  const double rate = ticks_to_rate(sampling_ticks_);
  const bool gen2 = imu_ == ImuGeneration::kLsm303ahtr;
  for (std::size_t slot = 0; slot < 2; ++slot) {
    const Triple& accel = slot == kLn ? layout_->ln_accel : layout_->wr_accel;
    if (!accel.present) continue;
    core::StreamInfo s;
    s.device = info_.id;
    s.name = info_.id + (slot == kLn ? "/accel_ln" : "/accel_wr");
    s.driver = "shimmer3";
    s.firmware = info_.firmware;
    s.accel.rate_hz = rate;
    if (slot == kLn) {
      s.accel_cal = effective_cal(CalSensor::kLnAccel);
      s.accel.model = gen2 ? "KXTC9-2050" : "KXRB5-2042";
      s.accel.range = 2.0 * kG;
      s.accel.resolution = 1.0 / s.accel_cal.sensitivity.x();
      // Table 3 "LS" characterises the KXRB5-2042; no verified figures for the KXTC9-2050 (0 = unknown:
      // the noise model measures them from the rest window).
      s.accel.noise_density = gen2 ? 0.0 : kLsNoiseDensity;
      s.accel.bandwidth_hz = gen2 ? 0.0 : kTable3BandwidthHz;
    } else {
      s.accel_cal = effective_cal(CalSensor::kWrAccel);
      s.accel.model = gen2 ? "LSM303AHTR" : "LSM303DLHC";
      s.accel.range = wr_range_g(static_cast<std::uint8_t>(current_range(CalSensor::kWrAccel)), imu_) * kG;
      // DLHC: 12-bit data left-justified in 16 bits, so one step is 16 counts (§4, verified).
      s.accel.resolution = (gen2 ? 1.0 : 16.0) / s.accel_cal.sensitivity.x();
      s.accel.noise_density = gen2 ? 0.0 : kWrNoiseDensity;
      s.accel.bandwidth_hz = gen2 ? 0.0 : kTable3BandwidthHz;
    }
    if (override_cal_) s.accel_cal = *override_cal_;
    s.has_gyro = layout_->gyro.present;
    // ±250/500/1000/2000 °/s by the gyro range code (§1.3).
    static constexpr std::array<double, 4> kGyroRangeDps = {250.0, 500.0, 1000.0, 2000.0};
    if (s.has_gyro)
      s.gyro_range = kGyroRangeDps[static_cast<std::size_t>(current_range(CalSensor::kGyro)) & 3u] * std::numbers::pi / 180.0;
    s.has_mag = layout_->mag.present;
    s.gyro_cal = effective_cal(CalSensor::kGyro);
    s.mag_cal = effective_cal(CalSensor::kMag);
    s.mag_unit = s.has_mag ? core::MagUnit::kGauss : core::MagUnit::kNone;
    s.counter_modulus = 0;
    if (stream_index_[slot] < 0) {
      stream_index_[slot] = static_cast<int>(streams_.size());
      streams_.push_back(s);
      sink_.on_stream(static_cast<std::size_t>(stream_index_[slot]), s);
    } else {
      core::StreamInfo& current = streams_[static_cast<std::size_t>(stream_index_[slot])];
      if (current != s) {
        current = s;
        sink_.on_stream(static_cast<std::size_t>(stream_index_[slot]), s);
      }
    }
  }
}

void Shimmer3Session::emit(core::RawSample& sample, double t, std::uint32_t lost) {
  sample.t = t;
  sample.lost_before = lost;
  sink_.on_sample(sample);
  ++stats_.samples;
  stats_.lost_samples += lost;
}

void Shimmer3Session::on_data(std::span<const std::uint8_t> packet) {
  if (!layout_) return;
  if (dirty_) publish();
  const PacketLayout& layout = *layout_;
  const std::uint8_t* p = packet.data();
  const std::uint8_t* ts = p + layout.timestamp_offset;
  std::uint32_t raw = ts[0] | (ts[1] << 8);
  if (layout.timestamp_bytes == 3) raw |= static_cast<std::uint32_t>(ts[2]) << 16;
  const TimestampUnwrapper::Step step = unwrapper_.push(raw, host_clock_ ? host_ns_ : 0);
  if (step.held == TimestampUnwrapper::Step::Held::kRelease) {
    for (std::size_t i = 0; i < held_count_; ++i)
      emit(held_[i], seconds(step.held_result.ticks), step.held_result.lost);
    held_count_ = 0;
  } else if (step.held == TimestampUnwrapper::Step::Held::kDrop) {
    // Its slot is counted as lost by the packet that proved it wrong.
    ++ts_stats_.corrupt;
    ++stats_.bad_length;
    held_count_ = 0;
  }
  const TimestampUnwrapper::Result& r = step.current;
  switch (r.kind) {
    case TimestampUnwrapper::Kind::kDuplicate:
      ++ts_stats_.duplicates;
      ++stats_.bad_length;
      return;
    case TimestampUnwrapper::Kind::kReordered:
      ++ts_stats_.reordered;
      ++stats_.bad_length;
      return;
    case TimestampUnwrapper::Kind::kInvalidZero:
      ++ts_stats_.invalid_zero;
      ++stats_.bad_length;
      return;
    case TimestampUnwrapper::Kind::kContradicted:
      ++ts_stats_.contradicted;
      ++stats_.bad_length;
      return;
    default:
      break;
  }
  core::RawSample sample;
  sample.host_ns = host_ns_;
  sample.flags = core::kAccInCounts;
  const auto read3 = [p](const Triple& t) {
    return core::Vec3(read_channel(p + t.axis[0].offset, t.axis[0].type),
                      read_channel(p + t.axis[1].offset, t.axis[1].type),
                      read_channel(p + t.axis[2].offset, t.axis[2].type));
  };
  if (layout.mag.present) {
    sample.mag = read3(layout.mag);
    sample.flags |= core::kMagValid | core::kMagInCounts;
  }
  if (layout.gyro.present) {
    sample.gyro = read3(layout.gyro);
    sample.flags |= core::kGyroValid | core::kGyroInCounts;
  }
  const bool hold = r.kind == TimestampUnwrapper::Kind::kHeld;
  for (std::size_t slot = 0; slot < 2; ++slot) {
    const Triple& accel = slot == kLn ? layout.ln_accel : layout.wr_accel;
    if (!accel.present || stream_index_[slot] < 0) continue;
    sample.stream = static_cast<core::StreamId>(stream_index_[slot]);
    sample.acc = read3(accel);
    if (hold)
      held_[held_count_++] = sample;
    else
      emit(sample, seconds(r.ticks), r.lost);
  }
}

}  // namespace gaitd::drivers::shimmer3
