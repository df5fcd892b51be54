#pragma once
// Payloads of the configuration and identity messages (xbus.md §2): Configuration (0x0D),
// OutputConfiguration (0xC0/0xC1), DeviceID, ProductCode, FirmwareRev, HardwareVersion.
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace gaitd::drivers::xsens {

// Configuration (0x0D), 118 bytes for one device ([LLCP] Table 13, xbus.md §2). Multi-device Xbus
// Master chains repeat the 20-byte per-device block; the first device's block is read.
struct Configuration {
  std::uint32_t master_id = 0;
  std::uint16_t period = 1152;  // 1/115200 s
  std::uint16_t skip_factor = 0;
  std::uint16_t syncin_mode = 0;
  std::uint16_t syncin_skip_factor = 0;
  std::uint32_t syncin_offset = 0;
  std::array<char, 8> date{};  // "YYYYMMDD"
  std::array<char, 8> time{};  // "HHMMSSHH"
  std::uint16_t num_devices = 1;
  std::uint32_t device_id = 0;
  std::uint16_t data_length = 0;  // legacy MTData payload length
  std::uint16_t output_mode = 0;
  std::uint32_t output_settings = 0;
  std::array<std::uint8_t, 8> tail{};  // Mk4/5: filter profile u16, FW major/minor/rev, filter type, version

  static constexpr std::size_t kSize = 118;
  static constexpr std::size_t kDeviceBlock = 20;
  // nullopt if the size is not 98 + 20·num_devices with num_devices ≥ 1.
  static std::optional<Configuration> parse(std::span<const std::uint8_t> payload);
  std::vector<std::uint8_t> serialize() const;
  double rate_hz() const { return 115200.0 / (double(period) * (double(skip_factor) + 1.0)); }
};

struct OutputEntry {
  std::uint16_t xdi = 0;
  std::uint16_t frequency = 0;  // Hz; 0x0000 / 0xFFFF = maximum (xbus.md §2)
};
inline constexpr std::size_t kMaxOutputEntries = 32;
// nullopt unless the payload is a whole number (≤ 32) of 4-byte entries.
std::optional<std::vector<OutputEntry>> parse_output_configuration(std::span<const std::uint8_t> payload);
std::vector<std::uint8_t> serialize_output_configuration(std::span<const OutputEntry> entries);

// DeviceID payload: 4 bytes, or 8 on the MTi-600 (00 00 00 00 + ID) ([LLCP] 5.3.2).
std::optional<std::uint64_t> parse_device_id(std::span<const std::uint8_t> payload);
// "mti-03700123": the DeviceID as 8 hex digits (16 for a 64-bit ID that does not fit).
std::string device_name(std::uint64_t device_id);
// Legacy (Mk1–3) devices by the DeviceID type nibble, bits 20–23: 0x1 Xbus Master, 0x3 MTi/MTx, 0x5 MTi-G (xbus.md §2).
bool is_legacy_device_id(std::uint64_t device_id);

// "1.8.2" from 3 (legacy) or 11 (modern: + build, SCM reference) bytes; "" otherwise ([LLCP] Table 4).
std::string parse_firmware(std::span<const std::uint8_t> payload);
// ASCII product code, with trailing spaces / NULs removed and other non-printable bytes replaced by '?'.
std::string parse_product_code(std::span<const std::uint8_t> payload);
// "2.0" from major, minor; "" if not 2 bytes.
std::string parse_hardware_version(std::span<const std::uint8_t> payload);

}  // namespace gaitd::drivers::xsens
