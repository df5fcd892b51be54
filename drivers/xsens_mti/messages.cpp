#include "drivers/xsens_mti/messages.hpp"

#include <cstdio>

#include "drivers/xsens_mti/xbus.hpp"

namespace gaitd::drivers::xsens {

std::optional<Configuration> Configuration::parse(std::span<const std::uint8_t> payload) {
  if (payload.size() < kSize) return std::nullopt;
  const std::uint8_t* p = payload.data();
  Configuration c;
  c.num_devices = load_u16(p + 96);
  if (c.num_devices == 0 || payload.size() != 98 + kDeviceBlock * std::size_t{c.num_devices}) return std::nullopt;
  c.master_id = load_u32(p + 0);
  c.period = load_u16(p + 4);
  c.skip_factor = load_u16(p + 6);
  c.syncin_mode = load_u16(p + 8);
  c.syncin_skip_factor = load_u16(p + 10);
  c.syncin_offset = load_u32(p + 12);
  for (int i = 0; i < 8; ++i) c.date[i] = static_cast<char>(p[16 + i]), c.time[i] = static_cast<char>(p[24 + i]);
  c.device_id = load_u32(p + 98);
  c.data_length = load_u16(p + 102);
  c.output_mode = load_u16(p + 104);
  c.output_settings = load_u32(p + 106);
  for (int i = 0; i < 8; ++i) c.tail[i] = p[110 + i];
  return c;
}

std::vector<std::uint8_t> Configuration::serialize() const {
  std::vector<std::uint8_t> out;
  out.reserve(kSize);
  put_u32(out, master_id);
  put_u16(out, period);
  put_u16(out, skip_factor);
  put_u16(out, syncin_mode);
  put_u16(out, syncin_skip_factor);
  put_u32(out, syncin_offset);
  for (char ch : date) out.push_back(static_cast<std::uint8_t>(ch));
  for (char ch : time) out.push_back(static_cast<std::uint8_t>(ch));
  out.resize(96, 0);  // reserved host and client blocks (32 + 32 bytes)
  put_u16(out, 1);    // one device: the 20-byte block below
  put_u32(out, device_id);
  put_u16(out, data_length);
  put_u16(out, output_mode);
  put_u32(out, output_settings);
  out.insert(out.end(), tail.begin(), tail.end());
  return out;
}

std::optional<std::vector<OutputEntry>> parse_output_configuration(std::span<const std::uint8_t> payload) {
  if (payload.size() % 4 != 0 || payload.size() / 4 > kMaxOutputEntries) return std::nullopt;
  std::vector<OutputEntry> entries;
  entries.reserve(payload.size() / 4);
  for (std::size_t i = 0; i < payload.size(); i += 4)
    entries.push_back({load_u16(payload.data() + i), load_u16(payload.data() + i + 2)});
  return entries;
}

std::vector<std::uint8_t> serialize_output_configuration(std::span<const OutputEntry> entries) {
  std::vector<std::uint8_t> out;
  out.reserve(entries.size() * 4);
  for (const OutputEntry& e : entries) put_u16(out, e.xdi), put_u16(out, e.frequency);
  return out;
}

std::optional<std::uint64_t> parse_device_id(std::span<const std::uint8_t> payload) {
  if (payload.size() == 4) return load_u32(payload.data());
  if (payload.size() == 8) return load_u64(payload.data());
  return std::nullopt;
}

std::string device_name(std::uint64_t device_id) {
  char text[32];
  if (device_id <= 0xFFFFFFFFull) {
    std::snprintf(text, sizeof text, "mti-%08X", static_cast<unsigned>(device_id));
  } else {
    std::snprintf(text, sizeof text, "mti-%016llX", static_cast<unsigned long long>(device_id));
  }
  return text;
}

bool is_legacy_device_id(std::uint64_t device_id) {
  if (device_id > 0xFFFFFFFFull) return false;
  const unsigned type = (device_id >> 20) & 0xF;
  return type == 0x1 || type == 0x3 || type == 0x5;
}

std::string parse_firmware(std::span<const std::uint8_t> payload) {
  // The 11-byte form adds a build number and an SCM reference; DeviceInfo shows major.minor.rev only.
  if (payload.size() != 3 && payload.size() != 11) return {};
  char text[24];
  std::snprintf(text, sizeof text, "%u.%u.%u", payload[0], payload[1], payload[2]);
  return text;
}

std::string parse_product_code(std::span<const std::uint8_t> payload) {
  std::string out;
  for (std::uint8_t b : payload) {
    if (b == 0) break;
    out.push_back(b >= 0x20 && b < 0x7F ? static_cast<char>(b) : '?');
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

std::string parse_hardware_version(std::span<const std::uint8_t> payload) {
  if (payload.size() != 2) return {};
  char text[16];
  std::snprintf(text, sizeof text, "%u.%u", payload[0], payload[1]);
  return text;
}

}  // namespace gaitd::drivers::xsens
