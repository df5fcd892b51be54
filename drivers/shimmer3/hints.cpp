#include "drivers/shimmer3/hints.hpp"

#include <cctype>
#include <cstdio>

namespace gaitd::drivers::shimmer3 {
namespace {

Expected<std::vector<std::uint8_t>> parse_hex(std::string_view text) {
  std::vector<std::uint8_t> out;
  int high = -1;
  for (char c : text) {
    if (c == ' ' || c == ':' || c == '-') continue;
    if (!std::isxdigit(static_cast<unsigned char>(c)))
      return make_error(Errc::kInvalidArgument, std::string("not a hex digit: '") + c + "'");
    const int v = std::isdigit(static_cast<unsigned char>(c)) ? c - '0' : std::tolower(c) - 'a' + 10;
    if (high < 0) {
      high = v;
    } else {
      out.push_back(static_cast<std::uint8_t>(high * 16 + v));
      high = -1;
    }
  }
  if (high >= 0) return make_error(Errc::kInvalidArgument, "odd number of hex digits");
  return out;
}

}  // namespace

std::optional<std::string> check_inquiry_text(std::string_view text) {
  auto bytes = parse_hex(text);
  if (!bytes) return bytes.error().message;
  return std::nullopt;  // whether the inquiry itself parses is the session's to say (with its message)
}

std::optional<std::string> check_imu_text(std::string_view text) {
  if (text == "lsm303dlhc" || text == "lsm303ahtr") return std::nullopt;
  return "must be lsm303dlhc or lsm303ahtr (got '" + std::string(text) + "')";
}

std::optional<std::string> check_timestamp_bytes_text(std::string_view text) {
  if (text == "2" || text == "3") return std::nullopt;
  return "must be 2 or 3 (got '" + std::string(text) + "')";
}

Expected<Hints> parse_hints(const SessionOptions& options) {
  Hints hints;
  for (const auto& [flag, text] : options.hints) {
    const std::string name = "--" + flag;
    if (flag == kHintInquiry) {
      auto bytes = parse_hex(text);
      if (!bytes) return make_error(Errc::kInvalidArgument, name + ": " + bytes.error().message);
      hints.inquiry = std::move(*bytes);
    } else if (flag == kHintImu) {
      if (auto problem = check_imu_text(text)) return make_error(Errc::kInvalidArgument, name + ": " + *problem);
      hints.imu = text == "lsm303ahtr" ? ImuGeneration::kLsm303ahtr : ImuGeneration::kLsm303dlhc;
    } else if (flag == kHintTimestampBytes) {
      if (auto problem = check_timestamp_bytes_text(text))
        return make_error(Errc::kInvalidArgument, name + ": " + *problem);
      hints.timestamp_bytes = text == "2" ? 2 : 3;
    } else {
      return make_error(Errc::kInvalidArgument, name + ": not an option of a Shimmer3 stream");
    }
  }
  return hints;
}

std::string hex_text(std::span<const std::uint8_t> bytes) {
  std::string out;
  char byte[4];
  for (std::uint8_t b : bytes) {
    std::snprintf(byte, sizeof byte, out.empty() ? "%02x" : " %02x", b);
    out += byte;
  }
  return out;
}

}  // namespace gaitd::drivers::shimmer3
