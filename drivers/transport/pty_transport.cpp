#include "drivers/transport/pty_transport.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <utility>

namespace gaitd::drivers {
namespace {

std::string errno_text(int err) { return std::strerror(err); }

speed_t speed_constant(std::uint32_t baud, bool& ok) {
  ok = true;
  switch (baud) {
    case 4800: return B4800;
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 921600: return B921600;
    case 2000000: return B2000000;
    case 3500000: return B3500000;
    case 4000000: return B4000000;
    default: ok = false; return B115200;
  }
}

// Raw 8N1, no flow control, reads return what is there (VMIN = 0, VTIME = 0; poll() does the waiting).
Expected<void> make_raw(int fd, std::uint32_t baud, const std::string& name) {
  termios tio{};
  if (tcgetattr(fd, &tio) != 0) return make_error(Errc::kIo, name + ": tcgetattr: " + errno_text(errno));
  cfmakeraw(&tio);
  tio.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | PARENB | CRTSCTS);
  tio.c_cflag |= CLOCAL | CREAD | CS8;
  tio.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  bool ok = true;
  const speed_t speed = speed_constant(baud, ok);
  if (!ok) return make_error(Errc::kInvalidArgument, name + ": unsupported baud rate " + std::to_string(baud));
  cfsetispeed(&tio, speed);
  cfsetospeed(&tio, speed);
  if (tcsetattr(fd, TCSANOW, &tio) != 0) return make_error(Errc::kIo, name + ": tcsetattr: " + errno_text(errno));
  return {};
}

}  // namespace

Expected<std::unique_ptr<PtyTransport>> PtyTransport::open(const std::string& path, std::uint32_t baud) {
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    return make_error(err == ENOENT ? Errc::kNotFound : Errc::kIo, path + ": open: " + errno_text(err));
  }
  auto transport = std::make_unique<PtyTransport>(fd, path);
  if (auto raw = make_raw(fd, baud == 0 ? 115200 : baud, path); !raw) return raw.error();
  return transport;
}

PtyTransport::PtyTransport(int fd, std::string name) : fd_(fd), name_(std::move(name)) {}

PtyTransport::~PtyTransport() {
  if (fd_ >= 0) ::close(fd_);
}

Expected<std::size_t> PtyTransport::read(std::span<std::uint8_t> buffer, std::int64_t timeout_ns) {
  pollfd pfd{fd_, POLLIN, 0};
  const int timeout_ms = timeout_ns <= 0 ? 0 : static_cast<int>((timeout_ns + 999'999) / 1'000'000);
  int ready = 0;
  do {
    ready = ::poll(&pfd, 1, timeout_ms);
  } while (ready < 0 && errno == EINTR);
  if (ready < 0) return make_error(Errc::kIo, name_ + ": poll: " + errno_text(errno));
  if (ready == 0) return std::size_t{0};
  if (pfd.revents & POLLNVAL) return make_error(Errc::kClosed, name_ + ": descriptor closed");
  const ssize_t n = ::read(fd_, buffer.data(), buffer.size());
  if (n > 0) return static_cast<std::size_t>(n);
  if (n == 0) return make_error(Errc::kClosed, name_ + ": end of file (device gone)");
  if (errno == EAGAIN || errno == EINTR) return std::size_t{0};
  // A pty slave whose master closed, or an unplugged USB serial adapter, reads EIO.
  if (errno == EIO || errno == ENXIO || errno == ENODEV) return make_error(Errc::kClosed, name_ + ": device gone (" + errno_text(errno) + ")");
  return make_error(Errc::kIo, name_ + ": read: " + errno_text(errno));
}

Expected<void> PtyTransport::write(std::span<const std::uint8_t> bytes) {
  std::size_t done = 0;
  int stalls = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      stalls = 0;
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno == EAGAIN) {
      // The other side is not reading; wait a bounded time rather than spin or block forever.
      pollfd pfd{fd_, POLLOUT, 0};
      if (::poll(&pfd, 1, 100) <= 0 && ++stalls >= 20)
        return make_error(Errc::kTimeout, name_ + ": write stalled for 2 s (peer not reading)");
      continue;
    }
    const int err = errno;
    if (err == EIO || err == ENXIO || err == ENODEV) return make_error(Errc::kClosed, name_ + ": device gone");
    return make_error(Errc::kIo, name_ + ": write: " + errno_text(err));
  }
  return {};
}

Expected<std::size_t> PtyTransport::write_some(std::span<const std::uint8_t> bytes) {
  while (true) {
    const ssize_t n = ::write(fd_, bytes.data(), bytes.size());
    if (n >= 0) return static_cast<std::size_t>(n);
    if (errno == EINTR) continue;
    if (errno == EAGAIN) return std::size_t{0};
    const int err = errno;
    if (err == EIO || err == ENXIO || err == ENODEV) return make_error(Errc::kClosed, name_ + ": device gone");
    return make_error(Errc::kIo, name_ + ": write: " + errno_text(err));
  }
}

Expected<void> PtyTransport::set_baud(std::uint32_t baud) { return make_raw(fd_, baud, name_); }

void PtyTransport::flush_input() { tcflush(fd_, TCIFLUSH); }

Expected<PtyPair> open_pty_pair() {
  const int master = ::posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (master < 0) return make_error(Errc::kIo, std::string("posix_openpt: ") + errno_text(errno));
  auto master_transport = std::make_unique<PtyTransport>(master, "pty-master");
  if (::grantpt(master) != 0 || ::unlockpt(master) != 0)
    return make_error(Errc::kIo, std::string("grantpt/unlockpt: ") + errno_text(errno));
  std::array<char, 128> name{};
  if (::ptsname_r(master, name.data(), name.size()) != 0)
    return make_error(Errc::kIo, std::string("ptsname: ") + errno_text(errno));
  // Opening the slave once and keeping it open means the master never reads EIO while no driver
  // has the port open, just as a real device keeps talking to an unopened serial port.
  const int keepalive = ::open(name.data(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (keepalive < 0) return make_error(Errc::kIo, std::string(name.data()) + ": open: " + errno_text(errno));
  auto slave_keepalive = std::make_unique<PtyTransport>(keepalive, name.data());
  if (auto raw = make_raw(keepalive, 115200, name.data()); !raw) return raw.error();
  PtyPair pair;
  pair.master = std::move(master_transport);
  pair.slave_path = name.data();
  pair.slave_keepalive = std::move(slave_keepalive);
  return pair;
}

}  // namespace gaitd::drivers
