#include "drivers/shimmer3/crc.hpp"

#include <array>

namespace gaitd::drivers::shimmer3 {

namespace {

// CRC-16/CCITT (poly 0x1021, not reflected), slicing by 8: Tk[x] is the register change of byte x
// followed by k zero bytes. Boost.CRC (boost::crc_optimal<16, 0x1021, 0xB0CA, 0, false, false>)
// computes the same one byte at a time; this is 3× faster, which the decode benchmark needs
// (docs/PERFORMANCE.md, "Shimmer3 decode"); crc_test checks both agree.
constexpr std::uint16_t kPoly = 0x1021;
constexpr std::uint16_t kInit = 0xB0CA;

using Table = std::array<std::array<std::uint16_t, 256>, 8>;

constexpr Table make_tables() {
  Table t{};
  for (unsigned x = 0; x < 256; ++x) {
    std::uint16_t c = static_cast<std::uint16_t>(x << 8);
    for (int bit = 0; bit < 8; ++bit) c = static_cast<std::uint16_t>((c & 0x8000) ? (c << 1) ^ kPoly : (c << 1));
    t[0][x] = c;
  }
  for (std::size_t k = 1; k < 8; ++k)
    for (unsigned x = 0; x < 256; ++x) {
      const std::uint16_t prev = t[k - 1][x];
      t[k][x] = static_cast<std::uint16_t>((prev << 8) ^ t[0][prev >> 8]);
    }
  return t;
}

constexpr Table kTables = make_tables();

inline std::uint16_t update(std::uint16_t crc, std::uint8_t byte) {
  return static_cast<std::uint16_t>((crc << 8) ^ kTables[0][((crc >> 8) ^ byte) & 0xFF]);
}

}  // namespace

std::uint16_t shimmer_crc(std::span<const std::uint8_t> bytes) {
  std::uint16_t crc = kInit;
  const std::uint8_t* p = bytes.data();
  std::size_t n = bytes.size();
  while (n >= 8) {
    crc = static_cast<std::uint16_t>(kTables[7][p[0] ^ (crc >> 8)] ^ kTables[6][p[1] ^ (crc & 0xFF)] ^
                                     kTables[5][p[2]] ^ kTables[4][p[3]] ^ kTables[3][p[4]] ^ kTables[2][p[5]] ^
                                     kTables[1][p[6]] ^ kTables[0][p[7]]);
    p += 8;
    n -= 8;
  }
  while (n-- > 0) crc = update(crc, *p++);
  // The firmware and every host API pad odd lengths with one zero byte (§1.2).
  if (bytes.size() % 2 != 0) crc = update(crc, 0x00);
  return crc;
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
