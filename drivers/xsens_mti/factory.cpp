// The registry entry of the Xsens MTi family (drivers/registry.hpp).
#include "drivers/registry.hpp"
#include "drivers/xsens_mti/driver.hpp"
#include "drivers/xsens_mti/emulator.hpp"
#include "drivers/xsens_mti/session.hpp"

namespace gaitd::drivers {

namespace {

std::unique_ptr<Session> make_xsens_session(SessionSink& sink, const SessionOptions& options) {
  return std::make_unique<xsens::XsensSession>(sink, options);
}

// xbus.md §5 (SDK scanner.cpp isXsensUsbDevice): Xsens VID 0x2639 with any PID except 0x0100 (the
// body pack), and the FTDI-based Xsens converters 0403:D388–D38F.
bool claims_xsens_usb(std::uint16_t vid, std::uint16_t pid) {
  if (vid == 0x2639) return pid != 0x0100;
  if (vid == 0x0403) return pid >= 0xD388 && pid <= 0xD38F;
  return false;
}

}  // namespace

extern const DriverFactory kXsensMtiFactory;
const DriverFactory kXsensMtiFactory = {
    "xsens-mti",
    &make_xsens_session,
    &xsens::make_driver,
    &xsens::make_emulator,
    &xsens::check_config,
    &claims_xsens_usb,
    false,
};

}  // namespace gaitd::drivers
