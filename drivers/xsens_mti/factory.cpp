// The registry entry of the Xsens MTi family (drivers/registry.hpp).
#include <array>

#include "drivers/registry.hpp"
#include "drivers/xsens_mti/driver.hpp"
#include "drivers/xsens_mti/emulator.hpp"
#include "drivers/xsens_mti/hints.hpp"
#include "drivers/xsens_mti/session.hpp"

namespace gaitd::drivers {

namespace {

std::unique_ptr<Session> make_xsens_session(SessionSink& sink, const SessionOptions& options) {
  return std::make_unique<xsens::XsensSession>(sink, options);
}

// output = "auto" | "mtdata2" | "legacy": which generation's messages to configure (xsens_mti.md).
std::optional<std::string> store_output(DeviceConfig& config, const ConfigValue& value) {
  const auto* text = std::get_if<std::string>(&value);
  if (text == nullptr) return std::string("must be a string (got ") + config_value_type(value) + ")";
  if (*text != "auto" && *text != "mtdata2" && *text != "legacy")
    return "must be one of auto, mtdata2, legacy (got \"" + *text + "\")";
  config.family[std::string(xsens::kKeyOutput)] = *text;
  return std::nullopt;
}

constexpr std::array<FamilyKey, 1> kKeys = {{{xsens::kKeyOutput, &store_output}}};

// xbus.md §5 (SDK scanner.cpp isXsensUsbDevice): Xsens VID 0x2639 with any PID except 0x0100 (the
// body pack), and the FTDI-based Xsens converters 0403:D388–D38F. Of these, only 2639:00xx (the
// MTi-10/100/G-700 series, which the kernel's xsens_mt binds as 0001…0017) has the vendor bulk
// interface gaitd opens with libusb; higher PIDs (Awinda, MTw, the FTDI-based MTi-1/600 development
// board 0300) and the converters are reached through their ttys.
constexpr std::array<UsbClaim, 3> kUsb = {{
    {0x2639, 0x0000, 0x00FF, true},
    {0x2639, 0x0101, 0xFFFF, false},
    {0x0403, 0xD388, 0xD38F, false},
}};

// A legacy MTData stream that does not start with its Configuration message.
constexpr std::array<DecodeOption, 2> kDecodeOptions = {{
    {xsens::kHintOutputMode, "legacy MTData: OutputMode (e.g. 0x0002)", &xsens::check_output_mode_text},
    {xsens::kHintOutputSettings, "legacy MTData: OutputSettings (e.g. 0x00000001)", &xsens::check_output_settings_text},
}};

}  // namespace

extern const DriverFactory kXsensMtiFactory;
const DriverFactory kXsensMtiFactory = {
    .name = "xsens-mti",
    .logger = xsens::kLogComponent,
    .live = true,
    .make_session = &make_xsens_session,
    .make_driver = &xsens::make_driver,
    .make_emulator = &xsens::make_emulator,
    .keys = kKeys,
    .decode_options = kDecodeOptions,
    .check_config = &xsens::check_config,
    .usb = kUsb,
    .probes_bluetooth = false,
};

}  // namespace gaitd::drivers
