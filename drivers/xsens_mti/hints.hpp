#pragma once
// What a raw legacy MTData stream needs told when no Configuration message heads it (DESIGN.md §4;
// `gaitctl decode/analyze --output-mode, --output-settings`): SessionOptions::hints parsed. The
// registry's decode options (factory.cpp) check the same texts before a session is made.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "core/expected.hpp"
#include "drivers/device_config.hpp"

namespace gaitd::drivers::xsens {

inline constexpr std::string_view kHintOutputMode = "output-mode";
inline constexpr std::string_view kHintOutputSettings = "output-settings";

struct Hints {
  std::optional<std::uint16_t> output_mode;      // OutputMode (xbus.md §6)
  std::optional<std::uint32_t> output_settings;  // OutputSettings
};

// Each says why a text is not a value of its hint (without the flag), nullopt if it is one:
// a decimal or 0x-hexadecimal integer that fits.
std::optional<std::string> check_output_mode_text(std::string_view text);
std::optional<std::string> check_output_settings_text(std::string_view text);

// Errors (kInvalidArgument) name the flag: "--output-mode: not an integer: x".
Expected<Hints> parse_hints(const SessionOptions& options);

}  // namespace gaitd::drivers::xsens
