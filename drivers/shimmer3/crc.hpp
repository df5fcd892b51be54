#pragma once
// CRC of the Shimmer3 link (docs/reference/shimmer3.md §1.2): CRC-16/CCITT, polynomial 0x1021,
// not reflected, initial value 0xB0CA, computed from the packet's first byte (the 0x00 data header
// or the FF ack); an odd-length input is padded with one 0x00 byte. Sent LSB first; 1-byte mode
// sends the LSB only.
#include <cstdint>
#include <span>

namespace gaitd::drivers::shimmer3 {

std::uint16_t shimmer_crc(std::span<const std::uint8_t> bytes);

// True if the `mode` (1 or 2) CRC bytes following `covered` match.
bool crc_matches(std::span<const std::uint8_t> covered, std::span<const std::uint8_t> crc_bytes);

// Appends the `mode` CRC bytes of `covered` (mode 0: nothing) into out[0..mode).
void write_crc(std::span<const std::uint8_t> covered, int mode, std::uint8_t* out);

}  // namespace gaitd::drivers::shimmer3
