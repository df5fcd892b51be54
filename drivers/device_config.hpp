#pragma once
// One [[device]] table of the configuration (DESIGN.md §7), and the options a raw stream needs
// because it carries no handshake (DESIGN.md §4).
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "core/sensor.hpp"

namespace gaitd::drivers {

// A value of a family's own [[device]] key as the configuration file wrote it (TOML boolean,
// integer, float or string).
using ConfigValue = std::variant<bool, std::int64_t, double, std::string>;

struct DeviceConfig {
  std::string driver;                // a live family of the registry: "xsens-mti" | "shimmer3"
  std::string port = "auto";         // path | "auto" | "usb:VID:PID[:SERIAL]" | "emulate:SCENARIO[,key=value…]"
  std::string name;                  // optional label; default: the device id
  double rate_hz = 0.0;              // 0 = driver default (Xsens 100 Hz legacy / 400 Hz MTData2, Shimmer3 512 Hz)
  std::vector<std::string> sensors;  // empty = driver default (Xsens: acc, gyr, mag; Shimmer3: accel_ln, accel_wr, mag)
  std::uint32_t baud = 0;            // 0 = detect (Xsens) / 115200
  // The family's own keys (DriverFactory::keys: Shimmer3 wr_range_g, Xsens output), as the family's
  // `store` checked and kept them; a key the table did not give is absent (the family's default).
  std::map<std::string, ConfigValue> family;
  // The daemon's read pacing while streaming (docs/CONFIGURATION.md): at most one read per this
  // interval unless a segment may be about to close; 0 = read every frame as it arrives.
  double read_pacing_ms = 8.0;
};

// `config.family[key]` as T, or `fallback` when absent (or, which a store never leaves, of another type).
template <class T>
T family_value(const DeviceConfig& config, const std::string& key, T fallback) {
  const auto it = config.family.find(key);
  if (it == config.family.end()) return fallback;
  const T* value = std::get_if<T>(&it->second);
  return value != nullptr ? *value : fallback;
}

// What is wrong with a [[device]] table, as the family that checked it says: the key (as [[device]]
// spells it; "driver" for the table as a whole) and why, so that the configuration reader points at
// the key's line without taking a message apart.
struct ConfigProblem {
  std::string key;
  std::string why;
};

// What a Session is told besides its bytes: where they come from, and for a raw byte stream without
// a handshake (`gaitctl decode`, `analyze --driver`) what the handshake would have said.
struct SessionOptions {
  // The port or file the bytes come from, as the live driver saw it (capture metadata): devices that
  // do not report a serial derive their id from it (Shimmer3 BtStream), so a replay names streams alike.
  std::string source;
  // Whether the host times given with the bytes are when they arrived (live, a capture) or made up
  // (a raw file, read as if at the line rate): only a real clock may overrule a device's timestamp.
  bool host_clock = true;
  // What the stream carries no handshake for, by the family's decode option (DriverFactory::
  // decode_options; `gaitctl decode/analyze --FLAG VALUE`): the flag without its dashes → the text as
  // given. The family's session parses them (shimmer3/hints.hpp, xsens_mti/hints.hpp).
  std::map<std::string, std::string> hints;
  // Calibration overrides (JSON file contents parsed by the caller), applied to every stream.
  std::optional<core::IntrinsicCalibration> accel_calibration;
};

}  // namespace gaitd::drivers
