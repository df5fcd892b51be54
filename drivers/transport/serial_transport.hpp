#pragma once
// A real serial port through libserialport: USB-serial adapters (FTDI ttyUSB, the Xsens converter
// cable, a native MTi bound by xsens_mt), on-board UARTs, Bluetooth rfcomm ports. Opened raw 8N1,
// no flow control, at the requested baud; reads wait with poll() and a timeout.
//
// Pseudo-terminals are not serial ports to libserialport 0.1.1 (no /sys/class/tty entry, TIOCMGET
// fails; STYLE.md): open those with PtyTransport.
//
// Low latency: FTDI adapters hold received bytes for their 16 ms latency timer before sending a
// USB packet, so 100–400 Hz data arrives in bursts (peers.md B3, the Xsens ROS driver's
// enable_low_latency). Setting ASYNC_LOW_LATENCY (TIOCSSERIAL) makes ftdi_sio use 1 ms. Ports that
// do not support it still open; low_latency() tells the caller what happened so it can log it.
#include <cstdint>
#include <memory>
#include <string>

#include "drivers/transport/transport.hpp"

struct sp_port;

namespace gaitd::drivers {

enum class LowLatency {
  kNotRequested,
  kEnabled,      // ASYNC_LOW_LATENCY is set (by us, or it already was)
  kUnsupported,  // the driver refused or ignored it; see low_latency_detail()
};
const char* low_latency_name(LowLatency state);

class SerialTransport final : public Transport {
 public:
  struct Options {
    std::uint32_t baud = 115200;  // xbus.md §5: all MTi generations default to 115k2 8N1
    bool low_latency = true;
    std::int64_t write_timeout_ns = 2'000'000'000;  // a write that cannot drain into the driver in time fails
  };

  // `path` as the user wrote it ("/dev/ttyUSB0", "/dev/serial/by-id/usb-Xsens_…", "/dev/rfcomm0").
  // Errors name the path: kNotFound (no such device), kBusy (in use), kUnsupported (not a serial
  // port libserialport knows, e.g. a pty), kInvalidArgument (bad baud), kIo otherwise (permission:
  // see docs/devices/ports.md).
  static Expected<std::unique_ptr<SerialTransport>> open(const std::string& path, Options options);
  static Expected<std::unique_ptr<SerialTransport>> open(const std::string& path) { return open(path, Options{}); }
  ~SerialTransport() override;
  SerialTransport(const SerialTransport&) = delete;
  SerialTransport& operator=(const SerialTransport&) = delete;

  // 0 on timeout; Errc::kClosed when the device vanished (hang-up, EIO), Errc::kIo otherwise.
  Expected<std::size_t> read(std::span<std::uint8_t> buffer, std::int64_t timeout_ns) override;
  // All bytes or an error: kTimeout if the port would not take them within write_timeout_ns.
  Expected<void> write(std::span<const std::uint8_t> bytes) override;
  Expected<void> set_baud(std::uint32_t baud) override;
  void flush_input() override;
  std::string describe() const override { return name_; }

  LowLatency low_latency() const { return low_latency_; }
  const std::string& low_latency_detail() const { return low_latency_detail_; }
  // The kernel device libserialport opened (symlinks such as /dev/serial/by-id/… resolved).
  const std::string& device_path() const { return device_path_; }
  std::uint32_t baud() const { return baud_; }

 private:
  SerialTransport(sp_port* port, int fd, std::string name, std::string device_path, Options options);
  void enable_low_latency();
  Error port_error(const std::string& what) const;

  sp_port* port_;
  int fd_;
  std::string name_;
  std::string device_path_;
  Options options_;
  std::uint32_t baud_;
  LowLatency low_latency_ = LowLatency::kNotRequested;
  std::string low_latency_detail_;
};

// The kernel tty a symlink such as /dev/serial/by-id/usb-…-if00-port0 leads to ("/dev/ttyUSB0"):
// the first name along the link chain that /sys/class/tty knows; `path` itself if it is one, or if
// it is no link. Links are resolved textually, so this also works inside a test bed.
std::string resolve_device_path(const std::string& path);

}  // namespace gaitd::drivers
