#pragma once
// The one syntax of a [[device]] `port` value (docs/devices/ports.md "What goes in port"), parsed
// in one place for the configuration, the device manager, the transports and the emulator:
//
//   auto                      auto-detection (the registry's USB claims, rfcomm for Bluetooth families)
//   /PATH                     an absolute device path, no control characters
//   usb:VID:PID[:SERIAL]      native USB; VID and PID 4 hex digits (either case), SERIAL printable, no ':'
//   emulate:SCENARIO[,OPTS]   an emulator; SCENARIO not empty (its own ':' options included), OPTS the
//                             emulator's key=value list, read by parse_emulated_port below
#include <cstdint>
#include <string>
#include <string_view>

#include "core/expected.hpp"
#include "drivers/emulator.hpp"

namespace gaitd::drivers {

struct UsbAddress {
  std::uint16_t vid = 0;
  std::uint16_t pid = 0;
  std::string serial;        // empty = any
  std::string text() const;  // "usb:2639:0017" or "usb:2639:0017:03700123" (ids in lower-case hex)
};

struct PortSpec {
  enum class Kind : std::uint8_t { kAuto, kPath, kUsb, kEmulate };
  Kind kind = Kind::kAuto;
  std::string path;      // kPath: as written
  UsbAddress usb;        // kUsb
  std::string scenario;  // kEmulate: "paper", "walk:shank:bouts=2"
  std::string options;   // kEmulate: after the first ',' ("model=mti-100,seed=1"); "" if none
};

// kInvalidArgument unless `text` is one of the forms above. The message says what is wrong and
// ends with the text it got, so it reads after "device[0].port: " as well as after "port ".
Expected<PortSpec> parse_port(std::string_view text);

// "emulate:paper,model=mti-legacy,seed=3" → the EmulatorConfig it asks for: the scenario, and each
// option (model, seed, rate, serial, sensor, repeat, the faults, the clock) checked against its
// range. kInvalidArgument naming the bad part. gaitd's device manager and `gaitctl simulate` read
// `emulate:` ports with it.
Expected<EmulatorConfig> parse_emulated_port(const std::string& port);

}  // namespace gaitd::drivers
