#pragma once
// The pure Shimmer3 codec (docs/ARCHITECTURE.md, "A device family"): framing of the device → host
// byte stream, inquiry and data-packet layout, calibration blocks and timestamp unwrapping. No I/O,
// no clock, no allocation after construction (except when a new inquiry arrives). Facts:
// docs/reference/shimmer3.md.
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "core/expected.hpp"
#include "core/sensor.hpp"
#include "drivers/session.hpp"
#include "drivers/shimmer3/protocol.hpp"

namespace gaitd::drivers::shimmer3 {

// ---------------------------------------------------------------------------------------------
// Inquiry response (§3.2) and the data-packet layout it implies (§4).

struct Inquiry {
  std::uint16_t sampling_ticks = 0;
  std::array<std::uint8_t, 7> config{};  // config setup bytes (4 on Shimmer3, 7 on Shimmer3R)
  std::uint8_t config_count = 4;
  std::uint8_t buffer_size = 0;
  std::vector<std::uint8_t> channels;  // ids in data-packet order
};

// `payload` starts after the 0x02 opcode. Fails (kCorrupt) on a short payload or zero rate.
Expected<Inquiry> parse_inquiry(std::span<const std::uint8_t> payload, std::uint8_t hw_id = kHwShimmer3);
// The inquiry response as the device sent it, with or without the leading FF ack (DESIGN.md §4
// `--inquiry HEX`), optionally followed by CRC bytes.
Expected<Inquiry> parse_inquiry_response(std::span<const std::uint8_t> bytes, std::uint8_t hw_id = kHwShimmer3);

struct FieldRef {
  std::uint16_t offset = 0;
  ChannelType type = ChannelType::kI16Le;
};
struct Triple {
  bool present = false;
  std::array<FieldRef, 3> axis{};  // X, Y, Z (by channel id, whatever their order in the packet)
};

struct PacketLayout {
  int timestamp_bytes = 3;
  std::uint16_t timestamp_offset = 1;  // after the 0x00 packet-type byte; 0 in stored records
  std::size_t size = 0;                // 1 (type) + timestamp + channels; CRC not included
  Triple ln_accel, wr_accel, mag, gyro;
};

// Largest packet the framer buffers: 255 channels of 3 bytes, 3-byte timestamp, header.
inline constexpr std::size_t kMaxPacketSize = 1 + 3 + 255 * 3;

// Fails (kUnsupported) on an unknown channel id or an incomplete X/Y/Z triple of a used sensor.
// header_bytes: 1 for Bluetooth data packets (the 0x00 type byte), 0 for SD-card records (§10).
Expected<PacketLayout> make_layout(std::span<const std::uint8_t> channels, int timestamp_bytes, bool mag_le,
                                   int header_bytes = 1);

// Reads one channel value as the signed/unsigned integer it is.
inline std::int32_t read_channel(const std::uint8_t* p, ChannelType type) {
  switch (type) {
    case ChannelType::kU12Le:
    case ChannelType::kU16Le:
      return static_cast<std::int32_t>(p[0] | (p[1] << 8));
    case ChannelType::kI16Le:
      return static_cast<std::int16_t>(p[0] | (p[1] << 8));
    case ChannelType::kI16Be:
      return static_cast<std::int16_t>((p[0] << 8) | p[1]);
    case ChannelType::kU16Be:
      return static_cast<std::int32_t>((p[0] << 8) | p[1]);
    case ChannelType::kU24Be:
      return static_cast<std::int32_t>((p[0] << 16) | (p[1] << 8) | p[2]);
    case ChannelType::kI24Be: {
      const std::int32_t v = (p[0] << 16) | (p[1] << 8) | p[2];
      return (v & 0x800000) ? v - 0x1000000 : v;
    }
    case ChannelType::kU8:
      return p[0];
  }
  return 0;
}

// ---------------------------------------------------------------------------------------------
// Calibration (§5).

enum class CalSensor : std::uint8_t { kLnAccel, kGyro, kMag, kWrAccel };

struct CalBlock {
  std::array<std::int16_t, 3> offset{};
  std::array<std::int16_t, 3> sensitivity{};
  std::array<std::int8_t, 9> alignment{};  // ×100, row-major
};
inline constexpr std::size_t kCalBlockSize = 21;

// The 21-byte block (§5.2). nullopt if all 0xFF or all 0x00 (uncalibrated, §5.2/§5.3).
std::optional<CalBlock> parse_cal_block(std::span<const std::uint8_t, kCalBlockSize> bytes);
void write_cal_block(const CalBlock& block, std::span<std::uint8_t, kCalBlockSize> out);

// Turns a block into an IntrinsicCalibration in the units RawSample uses: accel m/s², gyro rad/s
// (the wire sensitivity is 100·LSB/(deg/s), §5.2), mag gauss. Fails on a zero sensitivity or a
// singular alignment.
Expected<core::IntrinsicCalibration> to_intrinsic(const CalBlock& block, CalSensor sensor);

// Host-side defaults (§5.3). `range_code` is the device code (WR accel: as sent on the wire, so the
// LSM303AH remap applies; gyro: 0..3; mag: DLHC gain 1..7).
CalBlock default_cal_block(CalSensor sensor, ImuGeneration imu, std::uint8_t range_code);
core::IntrinsicCalibration default_calibration(CalSensor sensor, ImuGeneration imu, std::uint8_t range_code);

// ---------------------------------------------------------------------------------------------
// Timestamp unwrapping (§2).

// Classifies each timestamp by its modular forward distance from the last accepted one, as the
// firmware's own documentation prescribes (shimmer3.md §2 "Unwrap"): a duplicate, a packet a few
// periods late, or a 3-byte record stamped 0 is never a wrap (each would add a whole counter period,
// 512 s, to the rest of the stream); forward motion is the default, so a wrap after a long dropout
// stays a wrap.
class TimestampUnwrapper {
 public:
  // kContradicted: a step of more than half the counter range that the host clock says cannot have
  // passed — a packet more than the reorder window late, or a damaged timestamp (see push()).
  enum class Kind : std::uint8_t { kFirst, kForward, kDuplicate, kReordered, kInvalidZero, kHeld, kContradicted };
  struct Result {
    Kind kind = Kind::kFirst;
    std::uint64_t ticks = 0;  // unwrapped
    std::uint32_t lost = 0;   // samples missing before this one
  };
  // With verification on, a packet whose step is not exactly one period is held (kHeld) until the
  // next packet tells whether it opened a real gap or carried a corrupted timestamp; the next
  // push() then releases or drops it.
  struct Step {
    Result current;
    enum class Held : std::uint8_t { kNone, kRelease, kDrop } held = Held::kNone;
    Result held_result;  // kRelease: the held packet's result
  };

  // period_ticks 0 = rate unknown: no reorder window (every backward step is then a wrap).
  void configure(int timestamp_bytes, std::uint32_t period_ticks);
  // Links without CRC: a single flipped timestamp bit would otherwise fake a gap of up to half the
  // counter range and shift every later sample.
  void set_verify(bool on) { verify_ = on; }
  // The stream restarted (START_STREAMING): the next sample is accepted as is, without loss.
  void restart() { restart_ = true; }
  void reset();
  // `host_ns`: when the packet's bytes reached the host, 0 when no real clock is known (a raw file).
  // The counter's own rule reads a packet more than the reorder window late as a wrap (shimmer3.md
  // §2: a 2-byte counter wraps every 2 s). A real clock can see that: a forward step longer than
  // the host's elapsed time plus half the counter range (1 s on a 2-byte counter; more than any
  // buffering between device and host) did not happen. Such a packet is dropped and counted
  // (kContradicted); after kMaxContradicted in a row the counter itself went back (a device reset
  // without START_STREAMING) and the next packet opens a new run, without a loss claim.
  Step push(std::uint32_t raw, std::int64_t host_ns = 0);
  static constexpr std::uint32_t kMaxContradicted = 64;
  // Without verification every push decides at once.
  Result next(std::uint32_t raw, std::int64_t host_ns = 0) { return push(raw, host_ns).current; }
  // End of input: a held packet is released (nothing contradicts it any more). False if none.
  bool release_held(Result& result);

  std::uint64_t modulus() const { return modulus_; }
  std::uint64_t first_ticks() const { return first_; }
  bool holding() const { return held_; }
  // The reorder window W = min(8 periods, modulus / 8), 0 without a rate (shimmer3.md §2).
  std::uint64_t reorder_window() const;

 private:
  Result classify(std::uint32_t raw, std::int64_t host_ns);
  Result accept(std::uint32_t raw, std::uint64_t d, std::int64_t host_ns);
  bool contradicted(std::uint64_t d, std::int64_t host_ns) const;
  bool invalid_zero(std::uint32_t raw, std::uint64_t d) const;
  std::uint64_t forward(std::uint32_t raw) const { return (raw + modulus_ - prev_raw_) % modulus_; }
  std::uint64_t steps_of(std::uint64_t d) const { return period_ != 0 ? (d + period_ / 2) / period_ : 1; }

  std::uint64_t modulus_ = 1u << 24;
  std::uint32_t period_ = 0;
  bool verify_ = false;
  bool have_prev_ = false;
  bool restart_ = false;
  std::uint32_t prev_raw_ = 0;
  std::uint64_t prev_ticks_ = 0;
  std::uint64_t first_ = 0;
  bool held_ = false;
  std::uint32_t held_raw_ = 0;
  std::uint64_t held_d_ = 0;
  std::int64_t held_host_ns_ = 0;
  std::int64_t prev_host_ns_ = 0;     // of the last accepted packet; 0: none known
  std::uint32_t contradicted_ = 0;  // in a row
};

// ---------------------------------------------------------------------------------------------
// Framing of the device → host stream (§1.2, §6 "0x00 / 0xFF ambiguity").

class FrameHandler {
 public:
  virtual ~FrameHandler() = default;
  virtual void on_data(std::span<const std::uint8_t> packet) = 0;  // without CRC
  virtual void on_ack() = 0;
  virtual void on_nack() = 0;
  // `payload` follows the response opcode; `acked`: preceded by FF.
  virtual void on_response(std::uint8_t opcode, std::span<const std::uint8_t> payload, bool acked) = 0;
  virtual void on_instream(std::uint8_t sub_opcode, std::span<const std::uint8_t> payload, bool acked) = 0;
  // A raw stream turned out to carry CRC bytes (Framer::learn_crc); the framer uses them from now on.
  virtual void on_crc_learned(int /*crc_bytes*/) {}

  // Context the framer needs to decide between interpretations.
  virtual bool passive() const = 0;                              // never saw host bytes
  virtual bool response_pending(std::uint8_t opcode) const = 0;  // some sent command expects it
  virtual bool command_pending() const = 0;
  virtual bool newest_pending_is_ack_only() const = 0;
};

struct FramerConfig {
  std::size_t packet_size = 0;  // 0: no layout known, 0x00 starts nothing
  int crc_bytes = 0;            // 0, 1 or 2
  std::uint8_t hw_id = kHwShimmer3;
  std::uint16_t fw_id = 0;
  bool instream_ack_prefix = true;  // LS ≥ 0.15.4 `A3 00` drops the FF before unsolicited 8A (§1.2)
  // The firmware switches CRC mode while processing SET_CRC, so that command's own ack already
  // carries the new CRC (LS11/LSC ProcessCommand → SendResponse): ≥ 0 while such an ack is due.
  int ack_crc_bytes = -1;
  // Without CRC (§6 "0x00 / 0xFF ambiguity"): the next-byte check alone can lock onto a payload
  // field that is always 00/FF (a WR axis near zero), misaligned for good. A packet whose timestamp
  // is not one period after the last one is then only believed if the packet after it is aligned
  // too: its timestamp one period later, or back on the old grid.
  bool verify_alignment = false;
  int timestamp_bytes = 3;
  std::uint32_t period_ticks = 0;
};

class Framer {
 public:
  static constexpr std::size_t kBufferSize = 4096;

  explicit Framer(DecodeStats& stats) : stats_(stats) {}
  void feed(std::span<const std::uint8_t> bytes, FrameHandler& handler);
  FramerConfig& config() { return config_; }
  const FramerConfig& config() const { return config_; }
  std::size_t buffered() const { return length_; }
  // A new link (reconnect): drop partial input and the timestamp reference.
  void reset();
  // The input ended: decode a last data packet that no byte followed if its own checks pass (its
  // CRC, or without one a timestamp whole sample periods after the last packet's), a lone ack to a
  // pending command; count the rest as rejected.
  void finish(FrameHandler& handler);
  // The stream restarted: the next packet opens a new timeline.
  void forget_timeline() { have_last_ts_ = false; }

 private:
  enum class Outcome : std::uint8_t { kAccepted, kReject, kNeedMore };
  std::size_t process(const std::uint8_t* data, std::size_t length, FrameHandler& handler);
  Outcome try_data(const std::uint8_t* p, std::size_t avail, FrameHandler& handler, std::size_t& used);
  // kAccepted: the frame covering `covered` bytes from `start` carries a 2-byte CRC, now in use.
  Outcome learn_crc(const std::uint8_t* start, std::size_t covered, std::size_t avail, FrameHandler& handler);
  Outcome try_ff(const std::uint8_t* p, std::size_t avail, FrameHandler& handler, std::size_t& used);
  Outcome try_response(const std::uint8_t* p, std::size_t avail, bool acked, bool validate_next, FrameHandler& handler,
                       std::size_t& used);
  Outcome try_instream(const std::uint8_t* p, std::size_t avail, bool acked, FrameHandler& handler, std::size_t& used);
  Outcome try_plain(const std::uint8_t* p, std::size_t avail, bool nack, bool validate_next, FrameHandler& handler,
                    std::size_t& used);
  Outcome check_alignment(const std::uint8_t* p, std::size_t avail, const FrameHandler& handler);
  bool valid_next(std::uint8_t byte, const FrameHandler& handler) const;
  // No host bytes seen and no data packet yet: a raw stream's head, where responses (the inquiry,
  // the firmware version) are read without a command to match them.
  bool passive_handshake(const FrameHandler& handler) const { return handler.passive() && stats_.data_frames == 0; }
  bool frame_start(std::uint8_t byte, const FrameHandler& handler) const;
  void reject(std::size_t count);

  DecodeStats& stats_;
  FramerConfig config_;
  std::array<std::uint8_t, kBufferSize> buffer_{};
  std::size_t length_ = 0;
  bool resyncing_ = false;
  bool at_stream_start_ = true;
  bool have_last_ts_ = false;
  std::uint32_t last_ts_ = 0;  // timestamp of the last packet believed on its grid
};

}  // namespace gaitd::drivers::shimmer3
