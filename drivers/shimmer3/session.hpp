#pragma once
// The Shimmer3 session (drivers/session.hpp): learns the device's identity and configuration from
// the responses in both directions and turns data packets into RawSamples on two streams,
// `<id>/accel_ln` and `<id>/accel_wr`. Pure: no I/O, no clock. Facts: docs/reference/shimmer3.md.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "drivers/device_config.hpp"
#include "drivers/session.hpp"
#include "drivers/shimmer3/codec.hpp"

namespace gaitd::drivers::shimmer3 {

// Counters beyond DecodeStats (they are also folded into DecodeStats::bad_length).
struct TimestampStats {
  std::uint64_t duplicates = 0;
  std::uint64_t reordered = 0;
  std::uint64_t invalid_zero = 0;
  std::uint64_t corrupt = 0;       // without CRC: a timestamp the next packet proved wrong
  std::uint64_t contradicted = 0;  // a step the host clock says did not happen (TimestampUnwrapper::push)
};

// What a stored recording's header says that a live link learns in its handshake (sdlog.hpp):
// the decoder then reads its records as it reads Bluetooth data packets.
struct StoredConfiguration {
  FirmwareVersion firmware;
  std::uint8_t hw_id = kHwShimmer3;
  std::optional<std::array<std::uint8_t, 3>> daughter_card;  // board, revision, special revision
  std::optional<std::array<std::uint8_t, 6>> mac;
  Inquiry inquiry;  // sampling divider, config setup bytes, channels in record order
  // Per CalSensor (LN accel, gyro, mag, WR accel): the 21-byte blocks for the configured ranges.
  std::array<std::optional<std::array<std::uint8_t, kCalBlockSize>>, 4> calibration;
};

// How a command the host sent ended (for the driver's bounded waits).
enum class CommandStatus : std::uint8_t { kPending, kAcked, kNacked, kAnswered, kUnanswered, kUnknown };

class Shimmer3Session final : public Session, private FrameHandler {
 public:
  // Throws std::invalid_argument on unusable options (start-up only): an unparsable inquiry, an
  // unknown IMU name, a timestamp width other than 2 or 3.
  Shimmer3Session(SessionSink& sink, const SessionOptions& options);

  void on_bytes_in(std::span<const std::uint8_t> bytes, std::int64_t host_ns) override;
  void on_bytes_out(std::span<const std::uint8_t> bytes) override;
  void finish(std::int64_t host_ns) override;
  Error no_samples() const override;
  const DecodeStats& stats() const override { return stats_; }
  const DeviceInfo& device() const override { return info_; }
  std::span<const core::StreamInfo> streams() const override { return streams_; }

  // The port or file the bytes come from: the device id falls back to it when the device does not
  // report its MAC. Takes effect only before an id was derived from a MAC.
  void set_source(const std::string& source);
  // The driver opened a new connection (reconnect): the device forgot its link settings (CRC, the
  // in-stream ack prefix, a half-sent command) and stopped sensing; partial input is dropped.
  // What was learned about the device stays.
  void new_link();

  // Stored data (SD-card files): the header's configuration instead of a handshake, then one call
  // per record (timestamp + channels, no packet-type byte, no CRC). No framing is involved.
  void load_stored_configuration(const StoredConfiguration& stored);
  void on_stored_record(std::span<const std::uint8_t> record, std::int64_t host_ns);

  // For the driver: every complete command passed to on_bytes_out gets a sequence number (1, 2, …).
  std::uint64_t last_command_seq() const { return sent_seq_; }
  CommandStatus command_status(std::uint64_t seq) const;

  // What the session has learned.
  const std::optional<FirmwareVersion>& firmware() const { return firmware_; }
  std::optional<std::uint8_t> hardware_id() const { return hw_id_; }
  ImuGeneration imu() const { return imu_; }
  int timestamp_bytes() const;
  int crc_bytes() const { return framer_.config().crc_bytes; }
  bool streaming() const { return streaming_; }
  bool has_layout() const { return layout_.has_value(); }
  const std::optional<Inquiry>& inquiry() const { return inquiry_; }
  const std::optional<PacketLayout>& layout() const { return layout_; }
  std::uint16_t sampling_ticks() const { return sampling_ticks_; }
  std::optional<std::uint8_t> wr_range_code() const { return wr_range_code_; }
  bool mac_known() const { return mac_known_; }
  const TimestampStats& timestamp_stats() const { return ts_stats_; }
  // The raw timestamp of the first sample (t = 0), modulo the counter width.
  std::uint64_t first_timestamp() const { return unwrapper_.first_ticks() % unwrapper_.modulus(); }
  std::uint64_t unanswered_commands() const { return unanswered_; }
  std::uint8_t last_status_byte() const { return status_byte_; }

 private:
  struct Pending {
    std::uint64_t seq = 0;
    std::uint8_t opcode = 0;
    std::array<std::uint8_t, 24> args{};  // first bytes of the arguments (calibration SETs have 21)
    ResponseKind response;
  };
  struct DeviceCal {
    std::optional<core::IntrinsicCalibration> cal;  // nullopt: device says uncalibrated
    int range = -1;                                 // range code it belongs to, -1: not yet known
    bool read = false;                              // a block was received
  };
  enum StreamSlot : std::size_t { kLn = 0, kWr = 1 };

  // FrameHandler
  void on_data(std::span<const std::uint8_t> packet) override;
  void on_ack() override;
  void on_nack() override;
  void on_response(std::uint8_t opcode, std::span<const std::uint8_t> payload, bool acked) override;
  void on_instream(std::uint8_t sub_opcode, std::span<const std::uint8_t> payload, bool acked) override;
  void on_crc_learned(int crc_bytes) override;
  bool passive() const override { return !host_spoke_; }
  bool response_pending(std::uint8_t opcode) const override;
  bool command_pending() const override { return pending_count_ != 0; }
  bool newest_pending_is_ack_only() const override;

  void command_sent(const Pending& command);
  void complete(std::size_t index, CommandStatus status);
  void apply_ack(const Pending& command);
  void apply_inquiry(const Inquiry& inquiry);
  void apply_calibration(CalSensor sensor, std::span<const std::uint8_t> block);
  void set_firmware(const FirmwareVersion& firmware);
  void set_daughter_card(std::uint8_t board, std::uint8_t rev, std::uint8_t special);
  void set_id(std::string id);
  void rebuild_layout();
  void refresh_timestamps();
  void mark_dirty() { dirty_ = true; }
  void publish();
  core::IntrinsicCalibration effective_cal(CalSensor sensor) const;
  int current_range(CalSensor sensor) const;
  Pending& pending_at(std::size_t i) { return pending_[(pending_head_ + i) % pending_.size()]; }
  const Pending& pending_at(std::size_t i) const { return pending_[(pending_head_ + i) % pending_.size()]; }
  void drop_pending_front(std::size_t count, CommandStatus status);
  void message(const std::string& text);

  SessionSink& sink_;
  DecodeStats stats_;
  DeviceInfo info_;
  Framer framer_;
  std::vector<core::StreamInfo> streams_;
  std::array<int, 2> stream_index_ = {-1, -1};  // slot → session-local index

  // Host → device command parsing (commands may be split across calls).
  bool host_spoke_ = false;
  bool building_ = false;
  Pending building_cmd_;
  std::size_t building_have_ = 0;
  std::size_t building_need_ = 0;
  std::size_t building_fixed_ = 0;
  int building_length_index_ = -1;
  std::int64_t host_ns_ = 0;
  std::uint64_t sent_seq_ = 0;
  std::array<Pending, 32> pending_{};
  std::size_t pending_head_ = 0;
  std::size_t pending_count_ = 0;
  std::array<std::pair<std::uint64_t, CommandStatus>, 64> results_{};
  std::uint64_t unanswered_ = 0;

  // Learned state.
  std::optional<std::uint8_t> hw_id_;
  std::optional<FirmwareVersion> firmware_;
  std::optional<int> forced_timestamp_bytes_;
  ImuGeneration imu_ = ImuGeneration::kLsm303dlhc;
  bool imu_detected_ = false;
  std::optional<Inquiry> inquiry_;
  std::optional<PacketLayout> layout_;
  std::uint16_t sampling_ticks_ = 0;
  std::optional<std::uint8_t> wr_range_code_;
  std::optional<std::uint8_t> gyro_range_code_;
  std::optional<std::uint8_t> mag_gain_code_;
  std::array<DeviceCal, 4> device_cal_{};
  std::optional<core::IntrinsicCalibration> override_cal_;
  bool streaming_ = false;
  bool mac_known_ = false;
  std::string source_;
  bool id_from_source_ = true;
  std::uint8_t status_byte_ = 0;
  bool dirty_ = true;
  bool stored_ = false;          // fed records of a stored file (load_stored_configuration)
  int record_header_bytes_ = 1;  // the 0x00 packet-type byte of Bluetooth data packets

  TimestampUnwrapper unwrapper_;
  bool host_clock_ = true;  // SessionOptions::host_clock
  TimestampStats ts_stats_;
  std::array<core::RawSample, 2> held_{};  // the samples of a packet the unwrapper holds
  std::size_t held_count_ = 0;
  void emit(core::RawSample& sample, double t, std::uint32_t lost);
  double seconds(std::uint64_t ticks) const {
    return static_cast<double>(ticks - unwrapper_.first_ticks()) / kTicksPerSecond;
  }
  // The first bytes of the input, to say what it looks like when it gives no sample.
  std::array<std::uint8_t, 64> head_{};
  std::size_t head_length_ = 0;
  std::string layout_problem_;
};

// "shimmer3-XXXX" from the last two MAC bytes, as Shimmer names its devices (§7 NV_MAC_ADDRESS).
std::string device_id_from_mac(std::span<const std::uint8_t, 6> mac);
// A stable id from a port or file name: the last 4 hex digits of a MAC in it (rfcomm udev links,
// "/dev/serial/by-id/…-00066680A1B2"), else a 16-bit FNV-1a hash of the whole name.
std::string device_id_from_source(const std::string& source);

}  // namespace gaitd::drivers::shimmer3
