#include "drivers/shimmer3/crc.hpp"

#include <boost/crc.hpp>

namespace gaitd::drivers::shimmer3 {

namespace {
using ShimmerCrc = boost::crc_optimal<16, 0x1021, 0xB0CA, 0, false, false>;
}  // namespace

std::uint16_t shimmer_crc(std::span<const std::uint8_t> bytes) {
  ShimmerCrc crc;
  crc.process_bytes(bytes.data(), bytes.size());
  // The firmware and every host API pad odd lengths with one zero byte (§1.2).
  if (bytes.size() % 2 != 0) crc.process_byte(0x00);
  return static_cast<std::uint16_t>(crc.checksum());
}

bool crc_matches(std::span<const std::uint8_t> covered, std::span<const std::uint8_t> crc_bytes) {
  if (crc_bytes.empty() || crc_bytes.size() > 2) return false;
  const std::uint16_t crc = shimmer_crc(covered);
  if (crc_bytes[0] != static_cast<std::uint8_t>(crc & 0xFF)) return false;
  return crc_bytes.size() == 1 || crc_bytes[1] == static_cast<std::uint8_t>(crc >> 8);
}

void write_crc(std::span<const std::uint8_t> covered, int mode, std::uint8_t* out) {
  if (mode <= 0) return;
  const std::uint16_t crc = shimmer_crc(covered);
  out[0] = static_cast<std::uint8_t>(crc & 0xFF);
  if (mode >= 2) out[1] = static_cast<std::uint8_t>(crc >> 8);
}

}  // namespace gaitd::drivers::shimmer3
