#pragma once
// The driver registry: one entry per device family, listed explicitly in registry.cpp (a
// self-registering static library registers nothing; STYLE.md). A new family adds its folder and
// one line there.
#include <cstdint>
#include <memory>
#include <span>
#include <string_view>

#include "core/clock.hpp"
#include "core/expected.hpp"
#include "drivers/device_config.hpp"
#include "drivers/driver.hpp"
#include "drivers/emulator.hpp"
#include "drivers/session.hpp"

namespace gaitd::drivers {

struct DriverFactory {
  std::string_view name;  // "xsens-mti", "shimmer3"
  std::unique_ptr<Session> (*make_session)(SessionSink& sink, const SessionOptions& options);
  std::unique_ptr<Driver> (*make_driver)(const DeviceConfig& config, SessionSink& sink, const core::Clock& clock);
  // The error names what the family has no emulator for (model, scenario, rate).
  Expected<std::unique_ptr<Emulator>> (*make_emulator)(const EmulatorConfig& config);
  // What is wrong with a device's configuration for this family, found before any port is opened,
  // as kInvalidArgument "key: why" (key: a DeviceConfig field, as [[device]] spells it).
  Expected<void> (*check_config)(const DeviceConfig& config);
  // True if a USB device with this VID:PID is one of ours (auto-detection, udev rules).
  bool (*claims_usb)(std::uint16_t vid, std::uint16_t pid);
  // True if the family streams over Bluetooth SPP: auto-detection then probes rfcomm ports too.
  bool probes_bluetooth;
};

std::span<const DriverFactory* const> driver_factories();
const DriverFactory* find_driver(std::string_view name);

}  // namespace gaitd::drivers
