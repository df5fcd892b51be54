#pragma once
// The driver registry: one entry per device family, listed explicitly in registry.cpp (a
// self-registering static library registers nothing; STYLE.md). It is the only list of families:
// the configuration's driver names and family keys, the command lines' --driver / --device choices
// and the USB devices auto-detection claims all come from these entries. A new family adds its
// folder and one line in registry.cpp (docs/ARCHITECTURE.md "Adding a device family").
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "core/clock.hpp"
#include "core/expected.hpp"
#include "drivers/device_config.hpp"
#include "drivers/driver.hpp"
#include "drivers/emulator.hpp"
#include "drivers/session.hpp"

namespace gaitd::drivers {

// "a boolean", "an integer", "a float", "a string": for the family's messages.
const char* config_value_type(const ConfigValue& value);

// A [[device]] key only some families take. The keys every family takes (driver, port, name,
// rate_hz, sensors, baud, read_pacing_ms) are read by the daemon; a family key written for a
// family that does not list it is refused, naming the families that do.
struct FamilyKey {
  std::string_view key;  // as [[device]] spells it
  // Stores `value` in `config`, or says why it cannot, without the key ("must be 2, 4, 8 or 16 (got 6)").
  std::optional<std::string> (*store)(DeviceConfig& config, const ConfigValue& value);
};

// What a raw byte stream of the family may need told, as it carries no handshake (SessionOptions::
// hints): `gaitctl decode` and `analyze` offer `--<flag>` for every family's options.
struct DecodeOption {
  std::string_view flag;  // without the dashes: "inquiry"
  std::string_view help;  // for --help, without the family's name
  // Why `text` is not a value of it, without the flag ("must be 2 or 3 (got '4')"); nullopt if it is.
  std::optional<std::string> (*check)(std::string_view text);
};

// USB devices a family claims for auto-detection (VID, PID range, inclusive).
struct UsbClaim {
  std::uint16_t vid;
  std::uint16_t first_pid;
  std::uint16_t last_pid;
  // True: a native USB device gaitd can also open itself with libusb ("usb:VID:PID"; enumeration
  // lists it). False: a USB-serial adapter, reached through its tty only.
  bool native;
};

struct DriverFactory {
  std::string_view name;  // "xsens-mti", "shimmer3"
  // The component logger its driver and the device thread log to ([log] components).
  std::string_view logger;
  // False for a family that only reads files offline (shimmer3-sd): no [[device]] driver, no
  // emulator, not a choice of `gaitctl simulate --device`; still a --driver of decode and analyze.
  bool live;
  std::unique_ptr<Session> (*make_session)(SessionSink& sink, const SessionOptions& options);
  std::unique_ptr<Driver> (*make_driver)(const DeviceConfig& config, SessionSink& sink, const core::Clock& clock);
  // The error names what the family has no emulator for (model, scenario, rate).
  Expected<std::unique_ptr<Emulator>> (*make_emulator)(const EmulatorConfig& config);
  // The [[device]] keys only this family takes.
  std::span<const FamilyKey> keys;
  // The hints a raw stream of this family takes.
  std::span<const DecodeOption> decode_options;
  // What is wrong with a device's configuration for this family (the rates its devices run at,
  // its sensor names, …), found before any port is opened; nullopt if nothing.
  std::optional<ConfigProblem> (*check_config)(const DeviceConfig& config);
  // What auto-detection may open as this family (and what the udev rules should grant).
  std::span<const UsbClaim> usb;
  // True if the family streams over Bluetooth SPP: auto-detection then probes rfcomm ports too.
  bool probes_bluetooth;

  // True if a USB device with this VID:PID is one of ours (native or USB-serial).
  bool claims_usb(std::uint16_t vid, std::uint16_t pid) const;
  const FamilyKey* find_key(std::string_view key) const;
  const DecodeOption* find_decode_option(std::string_view flag) const;
};

std::span<const DriverFactory* const> driver_factories();
const DriverFactory* find_driver(std::string_view name);

// The names of the families, in registry order: every one (decode, analyze), or the live ones
// only ([[device]] driver, `gaitctl simulate --device`, `gaitd --simulate`).
enum class Families : std::uint8_t { kAll, kLive };
std::vector<std::string> driver_names(Families which);
// "xsens-mti, shimmer3": for messages.
std::string driver_list(Families which, std::string_view separator = ", ");
// The live families that list `key` among their own (empty: no family takes it).
std::vector<std::string> families_with_key(std::string_view key);
// Every family's decode option once, by flag (the first family's help), with the families that take it.
struct DecodeFlag {
  const DecodeOption* option;
  std::vector<std::string> families;
};
std::vector<DecodeFlag> decode_flags();
// The hints given for a raw stream of `driver`, checked by the family: an error (kInvalidArgument)
// names the flag ("--imu: must be …", "--inquiry: a shimmer3 option, not one of xsens-mti").
Expected<void> check_hints(std::string_view driver, const std::map<std::string, std::string>& hints);
// The emulator an `emulate:` port asks of `factory`; the error names the port and what the family
// lacks (model, scenario, rate). The configuration check builds one too, so no bad port gets to run.
Expected<std::unique_ptr<Emulator>> make_port_emulator(const DriverFactory& factory, const std::string& port);
// True if some family claims VID:PID as a native USB device (what USB enumeration lists).
bool claims_native_usb(std::uint16_t vid, std::uint16_t pid);

}  // namespace gaitd::drivers
