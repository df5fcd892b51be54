#include "drivers/shimmer3/sdlog.hpp"

#include "drivers/shimmer3/hints.hpp"

#include <algorithm>
#include <cstdio>
#include <string>

namespace gaitd::drivers::shimmer3 {

namespace {

// Header offsets (shimmer3.md §10.2; log-and-stream-common SDCard/shimmer_sd_header.h SDH_*).
constexpr std::size_t kSampleRate = 0;     // u16 LE sampling divider
constexpr std::size_t kSensors0 = 3;       // SENSORS0..2
constexpr std::size_t kConfig0 = 8;        // config setup bytes 0..3
constexpr std::size_t kTrialConfig0 = 16;  // bit 0x04: sync offsets lead each write buffer
constexpr std::size_t kMac = 24;           // 6 bytes
constexpr std::size_t kHwVersion = 30;     // u16 BE
constexpr std::size_t kFwType = 34;        // u16 BE, then major u16 BE, minor, internal
constexpr std::size_t kRtcDiff = 44;       // u64 BE
constexpr std::size_t kWrAccelCal = 76;    // the header's order: WR accel, gyro, mag, LN accel
constexpr std::size_t kGyroCal = 97;
constexpr std::size_t kMagCal = 118;
constexpr std::size_t kLnAccelCal = 139;
constexpr std::size_t kDaughterCard = 214;  // board id, revision, special revision
constexpr std::size_t kInitialTs4 = 251;    // bits 32–39, then bits 0–31 LE at 252–255

std::uint16_t be16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>((p[0] << 8) | p[1]);
}

}  // namespace

Expected<SdHeader> parse_sd_header(std::span<const std::uint8_t, kSdHeaderSize> b) {
  SdHeader h;
  h.hw_id = be16(&b[kHwVersion]);
  if (h.hw_id == kHwShimmer3R)
    return make_error(Errc::kUnsupported,
                      "SD header offset 30: a Shimmer3R file (384-byte header, other sensors): not supported");
  if (h.hw_id != kHwShimmer3)
    return make_error(Errc::kCorrupt, "SD header offset 30: hardware id " + std::to_string(h.hw_id) +
                                          " is not a Shimmer3 (3): not a Shimmer3 SD-card data file");
  h.firmware.id = be16(&b[kFwType]);
  if (h.firmware.id != kFwSdLog && h.firmware.id != kFwLogAndStream)
    return make_error(Errc::kCorrupt, "SD header offset 34: firmware id " + std::to_string(h.firmware.id) +
                                          " is neither SDLog (2) nor LogAndStream (3)");
  h.firmware.major = be16(&b[kFwType + 2]);
  h.firmware.minor = b[kFwType + 4];
  h.firmware.internal = b[kFwType + 5];
  h.sampling_ticks = static_cast<std::uint16_t>(b[kSampleRate] | (b[kSampleRate + 1] << 8));
  if (h.sampling_ticks == 0 || h.sampling_ticks == 0xFFFF)
    return make_error(Errc::kCorrupt,
                      "SD header offset 0: sampling divider " + std::to_string(h.sampling_ticks) + " is not a rate");
  h.sensors = b[kSensors0] | (b[kSensors0 + 1] << 8) | (static_cast<std::uint32_t>(b[kSensors0 + 2]) << 16);
  std::copy_n(&b[kConfig0], 4, h.config.begin());
  h.trial_config0 = b[kTrialConfig0];
  std::copy_n(&b[kMac], 6, h.mac.begin());
  std::copy_n(&b[kDaughterCard], 3, h.daughter_card.begin());
  for (std::size_t i = 0; i < 8; ++i) h.rtc_diff = (h.rtc_diff << 8) | b[kRtcDiff + i];
  // The 5-byte start time is not contiguous: its most significant byte comes first (§10.2).
  h.initial_timestamp = static_cast<std::uint64_t>(b[kInitialTs4]) << 32;
  for (std::size_t i = 0; i < 4; ++i)
    h.initial_timestamp |= static_cast<std::uint64_t>(b[kInitialTs4 + 1 + i]) << (8 * i);
  const auto block = [&](std::size_t offset) {
    std::array<std::uint8_t, 21> out{};
    std::copy_n(&b[offset], out.size(), out.begin());
    return out;
  };
  h.calibration[static_cast<std::size_t>(CalSensor::kLnAccel)] = block(kLnAccelCal);
  h.calibration[static_cast<std::size_t>(CalSensor::kGyro)] = block(kGyroCal);
  h.calibration[static_cast<std::size_t>(CalSensor::kMag)] = block(kMagCal);
  h.calibration[static_cast<std::size_t>(CalSensor::kWrAccel)] = block(kWrAccelCal);
  return h;
}

std::vector<std::uint8_t> sd_channels(std::uint32_t sensors, ImuGeneration imu) {
  // log-and-stream-common docs/SHIMMER3_STREAMING_DATA_FORMAT.md §4.1 (ShimSens_configureChannels
  // → ADC, I2C, SPI configurators), enable bits of §3.1.
  std::vector<std::uint8_t> ids;
  ids.reserve(48);
  const auto on = [sensors](std::uint32_t mask) { return (sensors & mask) != 0; };
  const auto add = [&ids](std::initializer_list<std::uint8_t> list) {
    for (std::uint8_t id : list) ids.push_back(id);
  };
  if (on(0x000080)) add({0x00, 0x01, 0x02});  // LN accel
  if (on(0x002000)) add({0x03});              // VBATT
  if (on(0x000002)) add({0x0D});              // ext A7
  if (on(0x000001)) add({0x0E});              // ext A6
  if (on(0x000800)) add({0x0F});              // ext A15
  if (on(0x000200)) add({0x11});              // int A12
  if (on(0x008000)) add({0x27, 0x28});        // strain (bridge amplifier) high, low
  if (on(0x000100)) add({0x12});              // int A13
  if (on(0x800000)) add({0x13});              // int A14
  if (on(0x000004))
    add({0x1C});  // GSR: the last analog channel; int A1 shares its input
  else if (on(0x000400))
    add({0x10});                              // int A1
  if (on(0x000040)) add({0x0A, 0x0B, 0x0C});  // gyro
  if (on(0x001000)) add({0x04, 0x05, 0x06});  // WR accel
  if (on(0x000020)) {
    if (imu == ImuGeneration::kLsm303dlhc)
      add({0x07, 0x09, 0x08});  // LSM303DLHC: X, Z, Y
    else
      add({0x07, 0x08, 0x09});
  }
  if (on(0x400000)) add({0x14, 0x15, 0x16});  // MPU accel
  if (on(0x200000)) add({0x17, 0x18, 0x19});  // MPU mag
  if (on(0x040000)) add({0x1A, 0x1B});        // BMP temperature, pressure
  if (on(0x000010))
    add({0x1D, 0x1E, 0x1F});  // ExG1 24-bit
  else if (on(0x100000))
    add({0x1D, 0x23, 0x24});  // ExG1 16-bit
  if (on(0x000008))
    add({0x20, 0x21, 0x22});  // ExG2 24-bit
  else if (on(0x080000))
    add({0x20, 0x25, 0x26});  // ExG2 16-bit
  return ids;
}

bool looks_like_sd_log(std::span<const std::uint8_t> head) {
  if (head.size() < kFwType + 2) return false;
  const std::uint16_t hw = be16(&head[kHwVersion]);
  const std::uint16_t fw = be16(&head[kFwType]);
  return hw == kHwShimmer3 && (fw == kFwSdLog || fw == kFwLogAndStream);
}

Shimmer3SdSession::Shimmer3SdSession(SessionSink& sink, const SessionOptions& options)
    : sink_(sink), options_(options), decoder_(sink, [&options] {
        // The header holds the layout; an --inquiry would contradict it.
        SessionOptions o = options;
        o.hints.erase(std::string(kHintInquiry));
        return o;
      }()) {}

void Shimmer3SdSession::start(std::int64_t /*host_ns*/) {
  auto parsed = parse_sd_header(header_bytes_);
  if (!parsed) {
    problem_ = parsed.error();
    own_.rejected_bytes += kSdHeaderSize;
    ++own_.resyncs;
    sink_.on_device_message(problem_->message);
    return;
  }
  header_ = *parsed;
  const SdHeader& h = *header_;
  StoredConfiguration stored;
  stored.firmware = h.firmware;
  stored.hw_id = static_cast<std::uint8_t>(h.hw_id);
  // The decoder refused bad hints at construction already.
  const Expected<Hints> hints = parse_hints(options_);
  ImuGeneration imu = hints ? hints->imu : ImuGeneration::kLsm303dlhc;
  // An unprogrammed daughter-card id (all FF) says nothing: --imu decides then.
  const bool card_known =
      !std::all_of(h.daughter_card.begin(), h.daughter_card.end(), [](std::uint8_t v) { return v == 0xFF; });
  if (card_known) {
    stored.daughter_card = h.daughter_card;
    imu = daughter_card_has_new_imu(h.daughter_card[0], h.daughter_card[1], h.daughter_card[2], kHwShimmer3)
              ? ImuGeneration::kLsm303ahtr
              : ImuGeneration::kLsm303dlhc;
  }
  stored.mac = h.mac;
  stored.inquiry.sampling_ticks = h.sampling_ticks;
  std::copy(h.config.begin(), h.config.end(), stored.inquiry.config.begin());
  stored.inquiry.config_count = 4;
  stored.inquiry.buffer_size = 1;
  stored.inquiry.channels = sd_channels(h.sensors, imu);
  for (std::size_t i = 0; i < h.calibration.size(); ++i) stored.calibration[i] = h.calibration[i];
  decoder_.load_stored_configuration(stored);
  if (!decoder_.layout()) {
    problem_ = make_error(
        Errc::kUnsupported, "the SD header's sensors (bitmap 0x" + [&] {
          char hex[8];
          std::snprintf(hex, sizeof hex, "%06X", static_cast<unsigned>(h.sensors));
          return std::string(hex);
        }() + ") give no decodable record");
    return;
  }
  record_size_ = decoder_.layout()->size;
  head_size_ = h.synced() ? kSdSyncHeadSize : 0;
  // A buffer is closed when the next record would not fit it (SDCard/shimmer_sd_write_buf.c
  // SdWrBuf_put), so it holds a whole number of records after its sync head; nothing pads it.
  records_per_block_ = record_size_ + head_size_ <= kSdBlockSize ? (kSdBlockSize - head_size_) / record_size_ : 0;
  if (records_per_block_ == 0)
    problem_ = make_error(
        Errc::kCorrupt, "SD records of " + std::to_string(record_size_) + " bytes do not fit a 512-byte write buffer");
}

void Shimmer3SdSession::on_bytes_in(std::span<const std::uint8_t> bytes, std::int64_t host_ns) {
  own_.bytes += bytes.size();
  std::size_t i = 0;
  if (!header_ && !problem_) {
    const std::size_t take = std::min(bytes.size(), kSdHeaderSize - header_have_);
    std::copy_n(bytes.begin(), take, header_bytes_.begin() + static_cast<std::ptrdiff_t>(header_have_));
    header_have_ += take;
    i = take;
    if (header_have_ == kSdHeaderSize) start(host_ns);
  }
  if (problem_) {
    own_.rejected_bytes += bytes.size() - i;
  } else if (header_) {
    while (i < bytes.size()) {
      const bool at_head = head_size_ != 0 && block_used_ == 0;
      const std::size_t need = at_head ? head_size_ : record_size_;
      const std::size_t take = std::min(need - pending_have_, bytes.size() - i);
      std::copy_n(bytes.begin() + static_cast<std::ptrdiff_t>(i), take,
                  pending_.begin() + static_cast<std::ptrdiff_t>(pending_have_));
      pending_have_ += take;
      i += take;
      if (pending_have_ < need) break;
      pending_have_ = 0;
      if (at_head) {
        // The sync offset (sign byte, u64 LE magnitude) of a synced trial: offsets to the master's
        // clock for multi-device alignment. The device time published stays the device's own.
        ++sync_heads_;
        if (pending_[0] > 1) ++own_.bad_length;
        block_used_ = head_size_;
        continue;
      }
      ++own_.frames;
      ++own_.data_frames;
      decoder_.on_stored_record(std::span<const std::uint8_t>(pending_.data(), record_size_), host_ns);
      block_used_ += record_size_;
      if (++block_records_ == records_per_block_) {
        block_used_ = 0;
        block_records_ = 0;
      }
    }
  }
  sync_stats();
}

void Shimmer3SdSession::finish(std::int64_t host_ns) {
  // A record cut by the end of the file (a card pulled mid-write) or a header never completed.
  if (!header_ && !problem_) own_.rejected_bytes += header_have_;
  own_.rejected_bytes += pending_have_;
  pending_have_ = 0;
  decoder_.finish(host_ns);
  sync_stats();
}

void Shimmer3SdSession::sync_stats() {
  const DecodeStats& d = decoder_.stats();
  stats_ = own_;
  stats_.samples = d.samples;
  stats_.lost_samples = d.lost_samples;
  stats_.bad_length += d.bad_length;
  stats_.device_errors = d.device_errors;
}

Error Shimmer3SdSession::no_samples() const {
  if (problem_) return *problem_;
  if (!header_)
    return make_error(Errc::kCorrupt, "the input (" + std::to_string(header_have_) +
                                          " bytes) is shorter than the 256-byte Shimmer3 SD header");
  const std::uint32_t sensors = header_->sensors;
  if (!(sensors & (kSensorLnAccel | kSensorWrAccel))) {
    char text[200];
    std::snprintf(text, sizeof text,
                  "the file logs neither accelerometer (sensors bitmap 0x%06X has neither the low-noise 0x000080 "
                  "nor the wide-range 0x001000)",
                  static_cast<unsigned>(sensors));
    return make_error(Errc::kUnsupported, text);
  }
  if (own_.frames == 0) return make_error(Errc::kCorrupt, "the file holds its 256-byte header and no record");
  return decoder_.no_samples();
}

}  // namespace gaitd::drivers::shimmer3
