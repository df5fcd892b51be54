#pragma once
// Xbus framing constants, message ids, error codes and the frame builder (docs/reference/xbus.md
// §1–§2). Pure: no I/O, no clock.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace gaitd::drivers::xsens {

inline constexpr std::uint8_t kPreamble = 0xFA;
inline constexpr std::uint8_t kBidMaster = 0xFF;  // stand-alone device / master (xbus.md §1)
inline constexpr std::uint8_t kBidFirst = 0x01;   // "first device", also answered by stand-alone MTs
inline constexpr std::uint8_t kExtendedLength = 0xFF;
// The SDK's XS_MAXDATALEN (8192 − 7); LLCP's 2048 is too small for eMTS replies of some devices (xbus.md §1).
inline constexpr std::size_t kMaxPayload = 8185;
inline constexpr std::size_t kStandardOverhead = 5;  // preamble, BID, MID, LEN, checksum
inline constexpr std::size_t kExtendedOverhead = 7;  // … plus the two EXT LEN bytes
inline constexpr std::size_t kMaxFrame = kMaxPayload + kExtendedOverhead;

// The output rates each generation can run at, shared by the driver, its configuration check and
// the emulator. MTData2: a divisor of 400 Hz ([LLCP] Table 16). Legacy MTData: SetPeriod in units
// of 1/115200 s, 225 (512 Hz) to 65535 (1.76 Hz) (xbus.md §2).
inline constexpr std::uint32_t kMaxInertialHz = 400;
inline constexpr std::uint16_t kMinPeriod = 225;
inline bool mtdata2_rate(double hz) {
  const double whole = std::round(hz);
  return whole == hz && whole >= 1 && whole <= kMaxInertialHz &&
         kMaxInertialHz % static_cast<std::uint32_t>(whole) == 0;
}
inline bool legacy_rate(double hz) {
  const double period = std::round(115200.0 / hz);
  return period >= kMinPeriod && period <= 65535;
}

// Message ids (xbus.md §2). A Req and its Set share one id; the reply is id + 1.
namespace mid {
inline constexpr std::uint8_t kReqDid = 0x00;
inline constexpr std::uint8_t kDeviceId = 0x01;
inline constexpr std::uint8_t kInitMt = 0x02;
inline constexpr std::uint8_t kInitMtResults = 0x03;
inline constexpr std::uint8_t kPeriod = 0x04;  // Req/SetPeriod
inline constexpr std::uint8_t kPeriodAck = 0x05;
inline constexpr std::uint8_t kReqDataLength = 0x0A;
inline constexpr std::uint8_t kDataLength = 0x0B;
inline constexpr std::uint8_t kReqConfiguration = 0x0C;
inline constexpr std::uint8_t kConfiguration = 0x0D;
inline constexpr std::uint8_t kRestoreFactoryDef = 0x0E;
inline constexpr std::uint8_t kRestoreFactoryDefAck = 0x0F;
inline constexpr std::uint8_t kGoToMeasurement = 0x10;
inline constexpr std::uint8_t kGoToMeasurementAck = 0x11;
inline constexpr std::uint8_t kReqFwRev = 0x12;
inline constexpr std::uint8_t kFirmwareRev = 0x13;
inline constexpr std::uint8_t kBaudrate = 0x18;  // Req/SetBaudrate
inline constexpr std::uint8_t kBaudrateAck = 0x19;
inline constexpr std::uint8_t kReqProductCode = 0x1C;
inline constexpr std::uint8_t kProductCode = 0x1D;
inline constexpr std::uint8_t kReqHardwareVersion = 0x1E;
inline constexpr std::uint8_t kHardwareVersion = 0x1F;
inline constexpr std::uint8_t kRunSelftest = 0x24;
inline constexpr std::uint8_t kSelftestResults = 0x25;
inline constexpr std::uint8_t kSyncSettings = 0x2C;
inline constexpr std::uint8_t kSyncSettingsAck = 0x2D;
inline constexpr std::uint8_t kGoToConfig = 0x30;
inline constexpr std::uint8_t kGoToConfigAck = 0x31;
inline constexpr std::uint8_t kMtData = 0x32;
inline constexpr std::uint8_t kReqData = 0x34;
inline constexpr std::uint8_t kReqDataAck = 0x35;
inline constexpr std::uint8_t kMtData2 = 0x36;
inline constexpr std::uint8_t kWakeUp = 0x3E;
inline constexpr std::uint8_t kWakeUpAck = 0x3F;
inline constexpr std::uint8_t kReset = 0x40;
inline constexpr std::uint8_t kResetAck = 0x41;
inline constexpr std::uint8_t kError = 0x42;
inline constexpr std::uint8_t kWarning = 0x43;
inline constexpr std::uint8_t kOptionFlags = 0x48;
inline constexpr std::uint8_t kOptionFlagsAck = 0x49;
inline constexpr std::uint8_t kUtcTime = 0x60;
inline constexpr std::uint8_t kUtcTimeAck = 0x61;
inline constexpr std::uint8_t kReqAvailableFilterProfiles = 0x62;
inline constexpr std::uint8_t kAvailableFilterProfiles = 0x63;
inline constexpr std::uint8_t kFilterProfile = 0x64;
inline constexpr std::uint8_t kFilterProfileAck = 0x65;
inline constexpr std::uint8_t kLatLonAlt = 0x6E;
inline constexpr std::uint8_t kLatLonAltAck = 0x6F;
inline constexpr std::uint8_t kLocationId = 0x84;
inline constexpr std::uint8_t kLocationIdAck = 0x85;
inline constexpr std::uint8_t kExtOutputMode = 0x86;
inline constexpr std::uint8_t kExtOutputModeAck = 0x87;
inline constexpr std::uint8_t kPortConfig = 0x8C;
inline constexpr std::uint8_t kPortConfigAck = 0x8D;
inline constexpr std::uint8_t kStringOutputType = 0x8E;
inline constexpr std::uint8_t kStringOutputTypeAck = 0x8F;
inline constexpr std::uint8_t kReqEmts = 0x90;
inline constexpr std::uint8_t kEmtsData = 0x91;
inline constexpr std::uint8_t kResetOrientation = 0xA4;
inline constexpr std::uint8_t kResetOrientationAck = 0xA5;
inline constexpr std::uint8_t kOutputConfiguration = 0xC0;  // Req/SetOutputConfiguration
inline constexpr std::uint8_t kOutputConfigurationAck = 0xC1;
inline constexpr std::uint8_t kOutputMode = 0xD0;  // Req/SetOutputMode (legacy)
inline constexpr std::uint8_t kOutputModeAck = 0xD1;
inline constexpr std::uint8_t kOutputSettings = 0xD2;  // Req/SetOutputSettings (legacy)
inline constexpr std::uint8_t kOutputSettingsAck = 0xD3;
inline constexpr std::uint8_t kOutputSkipFactor = 0xD4;
inline constexpr std::uint8_t kOutputSkipFactorAck = 0xD5;
inline constexpr std::uint8_t kErrorMode = 0xDA;
inline constexpr std::uint8_t kErrorModeAck = 0xDB;
inline constexpr std::uint8_t kTransmitDelay = 0xDC;
inline constexpr std::uint8_t kTransmitDelayAck = 0xDD;
inline constexpr std::uint8_t kCanConfig = 0xE6;
inline constexpr std::uint8_t kCanOutputConfig = 0xE8;
inline constexpr std::uint8_t kAlignmentRotation = 0xEC;
inline constexpr std::uint8_t kAlignmentRotationAck = 0xED;
}  // namespace mid

// The message's name ("GoToConfigAck"), or nullptr for an id outside the xbus.md §2 table.
const char* message_name(std::uint8_t message_id);
// Error (0x42) code meaning per xbus.md §2 ("invalid period"), or nullptr for an unlisted code.
const char* error_name(std::uint8_t code);
// "Error 0x04 (invalid / unimplemented message)" for logs and SessionSink::on_device_message.
std::string describe_error(std::span<const std::uint8_t> error_payload);

// Baud codes of Req/SetBaudrate (xbus.md §2); 0 for an unknown code / rate.
std::uint32_t baud_from_code(std::uint8_t code);

// One well-formed frame; `payload` borrows the framer's or the caller's buffer.
struct Frame {
  std::uint8_t bid = kBidMaster;
  std::uint8_t mid = 0;
  std::span<const std::uint8_t> payload;
};

// Checksum byte that makes Σ(bytes after the preamble) ≡ 0 (mod 256) (xbus.md §1).
std::uint8_t checksum_for(std::span<const std::uint8_t> bid_to_last_payload_byte);

// Appends one frame to `out`. Payloads of 255 bytes or more use the extended length (xbus.md §1,
// SDK `Xbus_setPayloadLength`). Payloads above kMaxPayload are truncated to it: callers are our
// own code (driver commands, emulator), which never build such frames.
void append_frame(std::vector<std::uint8_t>& out, std::uint8_t message_id, std::span<const std::uint8_t> payload,
                  std::uint8_t bid = kBidMaster);
std::vector<std::uint8_t> make_frame(std::uint8_t message_id, std::span<const std::uint8_t> payload = {},
                                     std::uint8_t bid = kBidMaster);

// Big-endian field helpers (xbus.md §1 "Endianness").
inline std::uint16_t load_u16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>((static_cast<unsigned>(p[0]) << 8) | p[1]);
}
inline std::uint32_t load_u32(const std::uint8_t* p) {
  return (static_cast<std::uint32_t>(p[0]) << 24) | (static_cast<std::uint32_t>(p[1]) << 16) |
         (static_cast<std::uint32_t>(p[2]) << 8) | p[3];
}
inline std::uint64_t load_u64(const std::uint8_t* p) {
  return (static_cast<std::uint64_t>(load_u32(p)) << 32) | load_u32(p + 4);
}
inline void put_u16(std::vector<std::uint8_t>& out, std::uint16_t v) {
  out.push_back(static_cast<std::uint8_t>(v >> 8));
  out.push_back(static_cast<std::uint8_t>(v));
}
inline void put_u32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) out.push_back(static_cast<std::uint8_t>(v >> shift));
}
inline void put_u64(std::vector<std::uint8_t>& out, std::uint64_t v) {
  put_u32(out, static_cast<std::uint32_t>(v >> 32));
  put_u32(out, static_cast<std::uint32_t>(v));
}

}  // namespace gaitd::drivers::xsens
