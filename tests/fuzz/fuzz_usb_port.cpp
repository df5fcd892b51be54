// parse_usb_port on arbitrary text (a config value): never crashes, and whatever it accepts
// round-trips through UsbAddress::text() to the same address.
#include <cstdint>
#include <string_view>

#include "drivers/transport/usb_transport.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto parsed = gaitd::drivers::parse_usb_port(text);
  if (!parsed) {
    if (parsed.error().code != gaitd::Errc::kInvalidArgument || parsed.error().message.empty()) __builtin_trap();
    return 0;
  }
  auto again = gaitd::drivers::parse_usb_port(parsed->text());
  if (!again || again->vid != parsed->vid || again->pid != parsed->pid || again->serial != parsed->serial) {
    __builtin_trap();
  }
  return 0;
}
