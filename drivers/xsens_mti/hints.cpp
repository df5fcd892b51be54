#include "drivers/xsens_mti/hints.hpp"

#include <charconv>

namespace gaitd::drivers::xsens {
namespace {

template <class T>
std::optional<T> parse_integer(std::string_view s) {
  int base = 10;
  if (s.starts_with("0x") || s.starts_with("0X")) {
    s.remove_prefix(2);
    base = 16;
  }
  T value{};
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), value, base);
  if (s.empty() || ec != std::errc() || ptr != s.data() + s.size()) return std::nullopt;
  return value;
}

template <class T>
std::optional<std::string> check_integer(std::string_view text) {
  if (parse_integer<T>(text)) return std::nullopt;
  return "not an integer: " + std::string(text);
}

}  // namespace

std::optional<std::string> check_output_mode_text(std::string_view text) { return check_integer<std::uint16_t>(text); }

std::optional<std::string> check_output_settings_text(std::string_view text) {
  return check_integer<std::uint32_t>(text);
}

Expected<Hints> parse_hints(const SessionOptions& options) {
  Hints hints;
  for (const auto& [flag, text] : options.hints) {
    const std::string name = "--" + flag;
    if (flag == kHintOutputMode) {
      hints.output_mode = parse_integer<std::uint16_t>(text);
      if (!hints.output_mode) return make_error(Errc::kInvalidArgument, name + ": not an integer: " + text);
    } else if (flag == kHintOutputSettings) {
      hints.output_settings = parse_integer<std::uint32_t>(text);
      if (!hints.output_settings) return make_error(Errc::kInvalidArgument, name + ": not an integer: " + text);
    } else {
      return make_error(Errc::kInvalidArgument, name + ": not an option of an Xsens stream");
    }
  }
  return hints;
}

}  // namespace gaitd::drivers::xsens
