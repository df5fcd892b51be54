#include "drivers/transport/port.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <sstream>

namespace gaitd::drivers {
namespace {

constexpr std::string_view kForms = "a device path (/dev/…), auto, usb:VID:PID[:SERIAL] or emulate:SCENARIO";
// Fault times beyond a week of device time are typing errors (and would overflow nanoseconds).
constexpr double kMaxFaultSeconds = 604800.0;
constexpr std::string_view kUsbForm = "usb:VID:PID[:SERIAL] with 4-digit hexadecimal VID and PID";

bool has_control(std::string_view s) {
  return std::any_of(s.begin(), s.end(), [](char c) { return static_cast<unsigned char>(c) < 0x20 || c == 0x7f; });
}

// The text quoted for a message: control bytes as '?', so a message is one printable line.
std::string quoted(std::string_view text) {
  std::string out = " (got \"";
  for (char c : text) out += static_cast<unsigned char>(c) < 0x20 || c == 0x7f ? '?' : c;
  return out + "\")";
}

Error bad(std::string_view why, std::string_view text) {
  return make_error(Errc::kInvalidArgument, std::string(why) + quoted(text));
}

std::string hex4(std::uint16_t value) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string text(4, '0');
  for (std::size_t i = 0; i < 4; ++i) text[i] = kDigits[(value >> (12 - 4 * i)) & 0xF];
  return text;
}

// Exactly four hex digits: "17" is refused, so that one device is not written two ways.
bool parse_id(std::string_view field, std::uint16_t& out) {
  if (field.size() != 4) return false;
  unsigned value = 0;
  const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), value, 16);
  if (ec != std::errc() || end != field.data() + field.size()) return false;
  out = static_cast<std::uint16_t>(value);
  return true;
}

Expected<PortSpec> parse_usb(std::string_view text) {
  const std::string usb_form(kUsbForm);
  std::string_view rest = text.substr(4);
  const std::size_t first = rest.find(':');
  if (first == std::string_view::npos) return bad("must be " + usb_form + ": no product id", text);
  const std::size_t second = rest.find(':', first + 1);
  PortSpec spec;
  spec.kind = PortSpec::Kind::kUsb;
  if (!parse_id(rest.substr(0, first), spec.usb.vid) ||
      !parse_id(rest.substr(first + 1, second == std::string_view::npos ? second : second - first - 1), spec.usb.pid))
    return bad("must be " + usb_form + ": an id is not 4 hex digits", text);
  if (second != std::string_view::npos) {
    const std::string_view serial = rest.substr(second + 1);
    if (serial.empty()) return bad("must be " + usb_form + ": empty serial", text);
    if (serial.find(':') != std::string_view::npos || has_control(serial))
      return bad("must be " + usb_form + ": the serial has a ':' or a control byte", text);
    spec.usb.serial = std::string(serial);
  }
  return spec;
}

}  // namespace

std::string UsbAddress::text() const {
  std::string text = "usb:" + hex4(vid) + ":" + hex4(pid);
  if (!serial.empty()) text += ":" + serial;
  return text;
}

Expected<PortSpec> parse_port(std::string_view text) {
  if (text.empty()) return make_error(Errc::kInvalidArgument, "must not be empty");
  PortSpec spec;
  if (text == "auto") return spec;
  if (text.front() == '/') {
    if (has_control(text)) return bad("a device path must not contain control characters", text);
    spec.kind = PortSpec::Kind::kPath;
    spec.path = std::string(text);
    return spec;
  }
  if (text.starts_with("usb:")) return parse_usb(text);
  if (text.starts_with("emulate:")) {
    std::string_view rest = text.substr(8);
    const std::size_t comma = rest.find(',');
    spec.kind = PortSpec::Kind::kEmulate;
    spec.scenario = std::string(rest.substr(0, comma));
    if (spec.scenario.empty()) return bad("emulate: needs a scenario, e.g. emulate:paper", text);
    if (has_control(rest)) return bad("an emulate: port must not contain control characters", text);
    if (comma != std::string_view::npos) spec.options = std::string(rest.substr(comma + 1));
    return spec;
  }
  return bad("must be " + std::string(kForms), text);
}

Expected<EmulatorConfig> parse_emulated_port(const std::string& port) {
  const Expected<PortSpec> spec = parse_port(port);
  if (!spec) return make_error(Errc::kInvalidArgument, "port: " + spec.error().message);
  if (spec->kind != PortSpec::Kind::kEmulate)
    return make_error(Errc::kInvalidArgument, "not an emulate: port: " + port);
  EmulatorConfig config;
  config.scenario = spec->scenario;
  std::stringstream parts(spec->options);
  std::string part;
  while (std::getline(parts, part, ',')) {
    const auto eq = part.find('=');
    if (eq == std::string::npos)
      return make_error(Errc::kInvalidArgument, "port '" + port + "': option '" + part + "' is not key=value");
    const std::string key = part.substr(0, eq), value = part.substr(eq + 1);
    auto number = [&](auto& out) -> bool {
      const auto* end = value.data() + value.size();
      auto [ptr, ec] = std::from_chars(value.data(), end, out);
      return ec == std::errc() && ptr == end;
    };
    // from_chars reads "nan" and "inf" too: every range below is finite.
    std::string range;  // what a bad value should have been, for the message
    auto probability = [&](double& out) {
      range = "a probability, 0 to 1";
      return number(out) && out >= 0.0 && out <= 1.0;
    };
    auto seconds = [&](double& out) {
      range = "seconds of device time, 0 to " + std::to_string(static_cast<int>(kMaxFaultSeconds));
      return number(out) && out >= 0.0 && out <= kMaxFaultSeconds;
    };
    bool ok = true;
    if (key == "model") {
      config.model = value;
    } else if (key == "seed") {
      ok = number(config.seed);
    } else if (key == "rate") {
      range = "Hz, above 0 and at most 10000";
      ok = number(config.rate_hz) && config.rate_hz > 0 && config.rate_hz <= 10000.0;
    } else if (key == "serial") {
      config.serial = value;
    } else if (key == "sensor") {
      ok = !value.empty();
      config.sensor = value;
    } else if (key == "repeat") {
      ok = value == "true" || value == "false";
      config.repeat = value == "true";
    } else if (key == "drop") {
      ok = probability(config.faults.drop_probability);
    } else if (key == "flip") {
      ok = probability(config.faults.bit_flip_rate);
    } else if (key == "truncate") {
      ok = probability(config.faults.truncate_probability);
    } else if (key == "stall_at") {
      ok = seconds(config.faults.stall_at_s);
    } else if (key == "stall_for") {
      ok = seconds(config.faults.stall_for_s);
    } else if (key == "disconnect_at") {
      ok = seconds(config.faults.disconnect_at_s);
    } else if (key == "reconnect_after") {
      ok = seconds(config.faults.reconnect_after_s);
    } else if (key == "drift") {  // device clock and link timing (docs/TIMING.md)
      ok = number(config.clock.drift_ppm) && std::abs(config.clock.drift_ppm) <= 1000.0;
    } else if (key == "wander") {
      ok = number(config.clock.wander_ppm) && std::abs(config.clock.wander_ppm) <= 1000.0;
    } else if (key == "latency") {
      ok = number(config.clock.latency_ms) && config.clock.latency_ms >= 0.0 && config.clock.latency_ms <= 1000.0;
    } else if (key == "link_stall") {
      ok = number(config.clock.stall_ms) && config.clock.stall_ms >= 0.0 && config.clock.stall_ms <= 10000.0;
    } else if (key == "link_stall_every") {
      ok = number(config.clock.stall_every_s) && config.clock.stall_every_s >= 0.0;
    } else {
      return make_error(Errc::kInvalidArgument, "port '" + port + "': unknown emulator option '" + key +
                                                    "' (model, seed, rate, serial, sensor, repeat, drop, flip, "
                                                    "truncate, stall_at, stall_for, disconnect_at, reconnect_after, "
                                                    "drift, wander, latency, link_stall, link_stall_every)");
    }
    if (!ok)
      return make_error(Errc::kInvalidArgument, "port '" + port + "': bad value for '" + key + "': " + value +
                                                    (range.empty() ? "" : " (" + range + ")"));
  }
  config.faults.seed = config.seed;
  config.clock.seed = config.seed;
  return config;
}

}  // namespace gaitd::drivers
