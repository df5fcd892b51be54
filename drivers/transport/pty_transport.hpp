#pragma once
// POSIX termios transport: any tty path (serial ports, /dev/rfcommN, pty slaves) opened raw, 8N1,
// with poll()-based timeouts. Also creates pseudo-terminal pairs for emulators and tests
// (libserialport cannot open ptys; STYLE.md).
#include <string>

#include "drivers/transport/transport.hpp"

namespace gaitd::drivers {

class PtyTransport final : public Transport {
 public:
  // Opens `path` raw 8N1 at `baud`. kNotFound if it does not exist, kIo otherwise.
  static Expected<std::unique_ptr<PtyTransport>> open(const std::string& path, std::uint32_t baud = 115200);
  // Wraps an already open file descriptor (takes ownership).
  PtyTransport(int fd, std::string name);
  ~PtyTransport() override;
  PtyTransport(const PtyTransport&) = delete;
  PtyTransport& operator=(const PtyTransport&) = delete;

  Expected<std::size_t> read(std::span<std::uint8_t> buffer, std::int64_t timeout_ns) override;
  Expected<void> write(std::span<const std::uint8_t> bytes) override;
  Expected<void> set_baud(std::uint32_t baud) override;
  void flush_input() override;
  std::string describe() const override { return name_; }
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
  std::string name_;
};

// A pseudo-terminal: the master end (owned here, raw) and the slave's path for the driver.
struct PtyPair {
  std::unique_ptr<PtyTransport> master;
  std::string slave_path;
};
// Creates a raw pty pair. The slave is kept open by a hidden descriptor so the master does not see
// EIO while no driver has the slave open; close_slave_keepalive() drops it (device "vanishes").
Expected<PtyPair> open_pty_pair();

}  // namespace gaitd::drivers
