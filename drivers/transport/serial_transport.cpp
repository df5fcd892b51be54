#include "drivers/transport/serial_transport.hpp"

#include <array>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <libserialport.h>
#include <limits>
#include <linux/serial.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <utility>

namespace gaitd::drivers {
namespace {

std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// now + timeout, saturated: a caller may pass INT64_MAX for "as long as it takes".
std::int64_t deadline_after(std::int64_t timeout_ns) {
  std::int64_t deadline = 0;
  if (__builtin_add_overflow(steady_ns(), std::max<std::int64_t>(0, timeout_ns), &deadline)) {
    deadline = std::numeric_limits<std::int64_t>::max();
  }
  return deadline;
}

int ceil_ms(std::int64_t ns) {
  if (ns <= 0) return 0;
  const std::int64_t ms = (ns + 999'999) / 1'000'000;
  return ms > INT_MAX ? INT_MAX : static_cast<int>(ms);
}

bool vanished(int err) {
  return err == EIO || err == ENXIO || err == ENODEV;
}

// libserialport reports SP_ERR_FAIL with the OS errno; the other codes carry no message.
Error sp_error(sp_return result, const std::string& where, const std::string& what) {
  switch (result) {
    case SP_ERR_ARG:
      return make_error(Errc::kInvalidArgument, where + ": " + what + ": invalid argument");
    case SP_ERR_MEM:
      return make_error(Errc::kIo, where + ": " + what + ": out of memory");
    case SP_ERR_SUPP:
      return make_error(Errc::kUnsupported, where + ": " + what + ": not supported by this port");
    case SP_ERR_FAIL:
    default: {
      const int code = sp_last_error_code();
      char* text = sp_last_error_message();
      std::string message = where + ": " + what + ": " + (text != nullptr ? text : "unknown error");
      sp_free_error_message(text);
      Errc errc = Errc::kIo;
      if (vanished(code)) {
        errc = Errc::kClosed;
      } else if (code == EBUSY) {
        errc = Errc::kBusy;
      } else if (code == ENOENT) {
        errc = Errc::kNotFound;
      } else if (code == EACCES || code == EPERM) {
        message += " (is the user in the port's group, usually dialout? see docs/devices/ports.md)";
      }
      return make_error(errc, std::move(message));
    }
  }
}

Expected<void> configure(sp_port* port, std::uint32_t baud, const std::string& name) {
  if (baud == 0 || baud > static_cast<std::uint32_t>(INT_MAX)) {
    return make_error(Errc::kInvalidArgument, name + ": unsupported baud rate " + std::to_string(baud));
  }
  sp_port_config* config = nullptr;
  if (sp_return r = sp_new_config(&config); r != SP_OK) return sp_error(r, name, "allocating a configuration");
  // One sp_set_config call: every libserialport setter re-reads and rewrites the whole termios.
  sp_return r = sp_set_config_baudrate(config, static_cast<int>(baud));
  if (r == SP_OK) r = sp_set_config_bits(config, 8);
  if (r == SP_OK) r = sp_set_config_parity(config, SP_PARITY_NONE);
  if (r == SP_OK) r = sp_set_config_stopbits(config, 1);
  if (r == SP_OK) r = sp_set_config_flowcontrol(config, SP_FLOWCONTROL_NONE);
  if (r == SP_OK) r = sp_set_config(port, config);
  sp_free_config(config);
  if (r != SP_OK) return sp_error(r, name, "setting " + std::to_string(baud) + " 8N1");
  return {};
}

}  // namespace

const char* low_latency_name(LowLatency state) {
  switch (state) {
    case LowLatency::kNotRequested:
      return "not requested";
    case LowLatency::kEnabled:
      return "enabled";
    case LowLatency::kUnsupported:
      return "unsupported";
  }
  return "?";
}

std::string resolve_device_path(const std::string& path) {
  // The first name in the chain that the kernel's tty class knows (/sys/class/tty/<name>) is the
  // one libserialport can use. Stopping there rather than at the end of the chain matters where
  // the device node itself is a link (umockdev links /dev/ttyUSB0 to the pty behind it).
  const auto known = [](const std::filesystem::path& p) {
    const std::string text = p.string();
    return text.rfind("/dev/", 0) == 0 && text.find('/', 5) == std::string::npos &&
           ::access(("/sys/class/tty/" + text.substr(5)).c_str(), F_OK) == 0;
  };
  std::filesystem::path current = path;
  // A bound on the chain: udev links are one level; a loop must not hang the open.
  for (int depth = 0; depth < 16 && !known(current); ++depth) {
    std::array<char, 4096> target{};
    const ssize_t n = ::readlink(current.c_str(), target.data(), target.size() - 1);
    if (n <= 0) break;
    const std::filesystem::path next(std::string(target.data(), static_cast<std::size_t>(n)));
    current = (next.is_absolute() ? next : current.parent_path() / next).lexically_normal();
  }
  return current.string();
}

Expected<std::unique_ptr<SerialTransport>> SerialTransport::open(const std::string& path, Options options) {
  if (path.empty()) return make_error(Errc::kInvalidArgument, "serial: empty port path");
  if (options.baud == 0 || options.baud > static_cast<std::uint32_t>(INT_MAX)) {
    return make_error(Errc::kInvalidArgument, path + ": unsupported baud rate " + std::to_string(options.baud));
  }
  // libserialport 0.1.1 looks the name up under /sys/class/tty/<name after /dev/>, so a udev
  // symlink (/dev/serial/by-id/…, the stable name) must be resolved to the kernel's name first.
  const std::string device = resolve_device_path(path);
  struct stat info {};
  if (::stat(device.c_str(), &info) != 0) {
    const int err = errno;
    return make_error(err == ENOENT ? Errc::kNotFound : Errc::kIo,
                      path + ": " + (err == ENOENT ? std::string("no such device") : std::strerror(err)));
  }
  sp_port* port = nullptr;
  if (sp_return r = sp_get_port_by_name(device.c_str(), &port); r != SP_OK) {
    if (r == SP_ERR_ARG) {
      return make_error(Errc::kUnsupported, path + ": not a serial port of the kernel's tty class (" + device +
                                                "); pseudo-terminals are opened by the pty transport");
    }
    return sp_error(r, path, "looking up the port");
  }
  if (sp_return r = sp_open(port, SP_MODE_READ_WRITE); r != SP_OK) {
    Error error = sp_error(r, path, "open");
    sp_free_port(port);
    return error;
  }
  if (auto ok = configure(port, options.baud, path); !ok) {
    sp_close(port);
    sp_free_port(port);
    return ok.error();
  }
  int fd = -1;
  if (sp_return r = sp_get_port_handle(port, &fd); r != SP_OK || fd < 0) {
    Error error = sp_error(r == SP_OK ? SP_ERR_FAIL : r, path, "getting the descriptor");
    sp_close(port);
    sp_free_port(port);
    return error;
  }
  // libserialport does not set close-on-exec; the daemon must not leak device ports to children.
  ::fcntl(fd, F_SETFD, ::fcntl(fd, F_GETFD) | FD_CLOEXEC);
  auto transport = std::unique_ptr<SerialTransport>(new SerialTransport(port, fd, path, device, options));
  if (options.low_latency) transport->enable_low_latency();
  return transport;
}

SerialTransport::SerialTransport(sp_port* port, int fd, std::string name, std::string device_path, Options options)
    : port_(port),
      fd_(fd),
      name_(std::move(name)),
      device_path_(std::move(device_path)),
      options_(options),
      baud_(options.baud) {}

SerialTransport::~SerialTransport() {
  sp_close(port_);
  sp_free_port(port_);
}

Error SerialTransport::port_error(const std::string& what) const {
  return sp_error(SP_ERR_FAIL, name_, what);
}

void SerialTransport::enable_low_latency() {
  serial_struct serial{};
  if (::ioctl(fd_, TIOCGSERIAL, &serial) != 0) {
    low_latency_ = LowLatency::kUnsupported;
    low_latency_detail_ = std::string("TIOCGSERIAL: ") + std::strerror(errno);
    return;
  }
  if ((serial.flags & ASYNC_LOW_LATENCY) == 0) {
    serial.flags |= ASYNC_LOW_LATENCY;
    if (::ioctl(fd_, TIOCSSERIAL, &serial) != 0) {
      low_latency_ = LowLatency::kUnsupported;
      low_latency_detail_ = std::string("TIOCSSERIAL: ") + std::strerror(errno);
      return;
    }
    // Some drivers accept the call and drop the flag; only a read-back proves it.
    serial_struct check{};
    if (::ioctl(fd_, TIOCGSERIAL, &check) != 0 || (check.flags & ASYNC_LOW_LATENCY) == 0) {
      low_latency_ = LowLatency::kUnsupported;
      low_latency_detail_ = "the driver did not keep ASYNC_LOW_LATENCY";
      return;
    }
  }
  low_latency_ = LowLatency::kEnabled;
  low_latency_detail_.clear();
}

Expected<std::size_t> SerialTransport::read(std::span<std::uint8_t> buffer, std::int64_t timeout_ns) {
  if (buffer.empty()) return std::size_t{0};
  const std::int64_t deadline = deadline_after(timeout_ns);
  while (true) {
    pollfd pfd{fd_, POLLIN, 0};
    const int ready = ::poll(&pfd, 1, ceil_ms(deadline - steady_ns()));
    if (ready < 0) {
      if (errno == EINTR) continue;
      return make_error(Errc::kIo, name_ + ": poll: " + std::strerror(errno));
    }
    if (ready == 0) return std::size_t{0};
    if ((pfd.revents & POLLNVAL) != 0) return make_error(Errc::kClosed, name_ + ": descriptor no longer valid");
    const bool hung_up = (pfd.revents & (POLLHUP | POLLERR)) != 0;
    if ((pfd.revents & POLLIN) != 0 || hung_up) {
      const sp_return n = sp_nonblocking_read(port_, buffer.data(), buffer.size());
      if (n > 0) return static_cast<std::size_t>(n);
      if (n < 0) return port_error("read");
      // With VMIN = VTIME = 0 a tty read returns 0 both when nothing is there and after a
      // hang-up; only the poll flags tell them apart.
      if (hung_up) return make_error(Errc::kClosed, name_ + ": hang-up (device unplugged?)");
    }
    if (steady_ns() >= deadline) return std::size_t{0};
  }
}

Expected<void> SerialTransport::write(std::span<const std::uint8_t> bytes) {
  std::size_t done = 0;
  const std::int64_t deadline = deadline_after(options_.write_timeout_ns);
  while (done < bytes.size()) {
    const int timeout_ms = ceil_ms(deadline - steady_ns());
    if (timeout_ms == 0) {
      return make_error(Errc::kTimeout, name_ + ": write timed out after " + std::to_string(done) + " of " +
                                            std::to_string(bytes.size()) + " bytes");
    }
    // sp_blocking_write treats a 0 ms timeout as "wait forever", hence the check above.
    const sp_return n =
        sp_blocking_write(port_, bytes.data() + done, bytes.size() - done, static_cast<unsigned>(timeout_ms));
    if (n < 0) return port_error("write");
    done += static_cast<std::size_t>(n);
  }
  return {};
}

Expected<void> SerialTransport::set_baud(std::uint32_t baud) {
  if (auto ok = configure(port_, baud, name_); !ok) return ok;
  baud_ = baud;
  return {};
}

void SerialTransport::flush_input() {
  sp_flush(port_, SP_BUF_INPUT);
}

}  // namespace gaitd::drivers
