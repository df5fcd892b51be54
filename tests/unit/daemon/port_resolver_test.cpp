// port = "auto": which plugged-in ports are candidates for a family, in which order.
#include "daemon/gaitd/port_resolver.hpp"

#include <gtest/gtest.h>

namespace gaitd::daemon {
namespace {

using drivers::PortInfo;

PortInfo tty_usb(std::string port, std::uint16_t vid, std::uint16_t pid, std::string twin = {}) {
  PortInfo p;
  p.kind = PortInfo::Kind::kSerial;
  p.bus = PortInfo::Bus::kUsb;
  p.port = std::move(port);
  p.usb_vid = vid;
  p.usb_pid = pid;
  p.same_device_as = std::move(twin);
  return p;
}

PortInfo native_usb(std::string port, std::uint16_t pid, std::string twin = {}) {
  PortInfo p = tty_usb(std::move(port), 0x2639, pid, std::move(twin));
  p.kind = PortInfo::Kind::kUsb;
  return p;
}

PortInfo rfcomm(std::string port) {
  PortInfo p;
  p.kind = PortInfo::Kind::kSerial;
  p.bus = PortInfo::Bus::kBluetooth;
  p.port = std::move(port);
  return p;
}

PortInfo builtin(std::string port) {
  PortInfo p;
  p.port = std::move(port);
  return p;
}

drivers::PortListing plugged() {
  drivers::PortListing l;
  l.ports = {
      builtin("/dev/ttyS0"),
      tty_usb("/dev/ttyUSB0", 0x0403, 0x6001),                          // somebody's FTDI cable
      tty_usb("/dev/ttyUSB1", 0x2639, 0x0017, "usb:2639:0017:03700123"),  // MTi bound by xsens_mt
      tty_usb("/dev/ttyUSB2", 0x0403, 0xd38b),                          // Xsens USB-serial converter
      native_usb("usb:2639:0017:03700123", 0x0017, "/dev/ttyUSB1"),
      native_usb("usb:2639:0300:03880001", 0x0300),  // MTi-600 with no tty
      rfcomm("/dev/rfcomm0"),
  };
  return l;
}

TEST(PortResolver, XsensTakesItsTtysThenNativeUsbNeverForeignAdaptersOrBluetooth) {
  const auto& xsens = *drivers::find_driver("xsens-mti");
  EXPECT_EQ(auto_port_candidates(plugged(), xsens, {}),
            (std::vector<std::string>{"/dev/ttyUSB1", "/dev/ttyUSB2", "usb:2639:0300:03880001"}));
}

TEST(PortResolver, ShimmerProbesOnlyBluetoothPorts) {
  const auto& shimmer = *drivers::find_driver("shimmer3");
  EXPECT_EQ(auto_port_candidates(plugged(), shimmer, {}), (std::vector<std::string>{"/dev/rfcomm0"}));
}

TEST(PortResolver, PortsHeldByOtherDevicesAreLeftOutUnderEitherName) {
  const auto& xsens = *drivers::find_driver("xsens-mti");
  // Another device opened the MTi through libusb: its ttyUSB twin is the same device.
  EXPECT_EQ(auto_port_candidates(plugged(), xsens, {"usb:2639:0017:03700123", "/dev/ttyUSB2"}),
            (std::vector<std::string>{"usb:2639:0300:03880001"}));
}

TEST(PortResolver, NothingPluggedInGivesNoCandidate) {
  const auto& xsens = *drivers::find_driver("xsens-mti");
  EXPECT_TRUE(auto_port_candidates({}, xsens, {}).empty());
}

}  // namespace
}  // namespace gaitd::daemon
