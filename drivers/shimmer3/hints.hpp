#pragma once
// What a raw Shimmer3 byte stream needs told because it carries no handshake (DESIGN.md §4;
// `gaitctl decode/analyze --inquiry, --imu, --timestamp-bytes`): SessionOptions::hints parsed. The
// registry's decode options (factory.cpp) check the same texts before a session is made.
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/expected.hpp"
#include "drivers/device_config.hpp"
#include "drivers/shimmer3/protocol.hpp"

namespace gaitd::drivers::shimmer3 {

inline constexpr std::string_view kHintInquiry = "inquiry";
inline constexpr std::string_view kHintImu = "imu";
inline constexpr std::string_view kHintTimestampBytes = "timestamp-bytes";

struct Hints {
  std::vector<std::uint8_t> inquiry;  // as the device sent it (FF ack optional), empty: none
  ImuGeneration imu = ImuGeneration::kLsm303dlhc;
  std::optional<int> timestamp_bytes;  // 2 or 3; none: from the firmware's responses, else 3
};

// Each says why a text is not a value of its hint (without the flag), nullopt if it is one.
std::optional<std::string> check_inquiry_text(std::string_view text);
std::optional<std::string> check_imu_text(std::string_view text);
std::optional<std::string> check_timestamp_bytes_text(std::string_view text);

// Errors (kInvalidArgument) name the flag: "--imu: must be lsm303dlhc or lsm303ahtr (got 'x')".
Expected<Hints> parse_hints(const SessionOptions& options);
// An inquiry as --inquiry takes it ("ff 02 40 …"), for captures' notes and tests.
std::string hex_text(std::span<const std::uint8_t> bytes);

}  // namespace gaitd::drivers::shimmer3
