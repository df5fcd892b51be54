#pragma once
// POSIX termios transport: any tty path (serial ports, /dev/rfcommN, pty slaves) opened raw, 8N1,
// with poll()-based timeouts. Also creates pseudo-terminal pairs for emulators and tests
// (libserialport cannot open ptys; STYLE.md).
#include <memory>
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
  // Writes what the kernel takes now without waiting (0 when the peer's buffer is full).
  Expected<std::size_t> write_some(std::span<const std::uint8_t> bytes);

 private:
  int fd_ = -1;
  std::string name_;
};

// A pseudo-terminal: the master end (owned here, raw) and the slave's path for the driver.
struct PtyPair {
  std::unique_ptr<PtyTransport> master;
  std::string slave_path;
  // Keeps the slave open so the master does not read EIO while no driver has the port open. Never
  // read from it. Destroy master and keepalive together to make the device vanish.
  std::unique_ptr<PtyTransport> slave_keepalive;
};
// Creates a raw (8N1, no echo, no line editing) pty pair.
Expected<PtyPair> open_pty_pair();

}  // namespace gaitd::drivers
