#pragma once
// `port = "auto"` (DESIGN.md §7): which of the ports plugged in right now may be this device.
// The device manager rescans on every connection attempt (that is the hot-plug path: a device that
// arrives is found at the next attempt, one that leaves fails its link), claims the first candidate
// no other device holds, and lets the driver's handshake be the probe — a port whose handshake fails
// is skipped until every candidate has been tried.
#include <set>
#include <string>
#include <vector>

#include "drivers/registry.hpp"
#include "drivers/transport/port_enumeration.hpp"

namespace gaitd::daemon {

// Candidate `port` strings for `family`, best first: USB-serial ports whose VID:PID the family
// claims (the kernel's tty is preferred to the native USB name of the same device), then native
// USB devices it claims, then — for families that stream over Bluetooth SPP — rfcomm ports.
// Ports in `taken` (held by other devices, under either of their names) are left out.
std::vector<std::string> auto_port_candidates(const drivers::PortListing& listing,
                                              const drivers::DriverFactory& family,
                                              const std::set<std::string>& taken);

}  // namespace gaitd::daemon
