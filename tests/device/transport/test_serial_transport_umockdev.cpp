// The libserialport backend against an emulated FTDI ttyUSB0 (tests/data/umockdev/ftdi_ttyusb.umockdev):
// umockdev backs /dev/ttyUSB0 with a real pty whose master end plays the device, and the modem-line
// shim answers the ioctls a pty lacks. Checked: enumeration (VID/PID/serial/product, Bluetooth),
// open by kernel name and by a by-id symlink, 8N1 and baud as the kernel sees them, low latency set
// (and refused, and dropped), write, read with timeout, flush, and unplug.
#include <array>
#include <chrono>
#include <cstdlib>
#include <fcntl.h>
#include <filesystem>
#include <linux/serial.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <thread>
#include <unistd.h>
#include <vector>

#include "drivers/transport/port_enumeration.hpp"
#include "drivers/transport/serial_transport.hpp"
#include "tests/device/transport/umockdev_support.hpp"

namespace gaitd::drivers {
namespace {

using Bytes = std::vector<std::uint8_t>;
constexpr std::int64_t kMs = 1'000'000;
constexpr const char* kTtySysfs = "/sys/devices/pci0000:00/0000:00:14.0/usb1/1-2/1-2:1.0/ttyUSB0/tty/ttyUSB0";

class SerialTransportUmockdev : public gaitd::testing::UmockdevTest {
 protected:
  void SetUp() override {
    UmockdevTest::SetUp();
    ::unsetenv("GAITD_SHIM_SERIAL_STRUCT");
    ASSERT_NO_FATAL_FAILURE(add_devices("ftdi_ttyusb.umockdev"));
    device_ = umockdev_testbed_get_dev_fd(testbed_, "/dev/ttyUSB0");
    ASSERT_GE(device_, 0) << "umockdev gave no pty master for /dev/ttyUSB0";
  }
  void TearDown() override {
    ::unsetenv("GAITD_SHIM_SERIAL_STRUCT");
    UmockdevTest::TearDown();
  }

  // What the device sends.
  void device_sends(const Bytes& bytes) const {
    ASSERT_EQ(::write(device_, bytes.data(), bytes.size()), static_cast<ssize_t>(bytes.size()));
  }
  // What the device received, waiting up to 2 s for `count` bytes.
  Bytes device_receives(std::size_t count) const {
    Bytes got;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    while (got.size() < count && std::chrono::steady_clock::now() < deadline) {
      pollfd pfd{device_, POLLIN, 0};
      if (::poll(&pfd, 1, 50) <= 0) continue;
      std::array<std::uint8_t, 256> buffer{};
      const ssize_t n = ::read(device_, buffer.data(), std::min(buffer.size(), count - got.size()));
      if (n > 0) got.insert(got.end(), buffer.begin(), buffer.begin() + n);
    }
    return got;
  }
  // Reads through the transport until `count` bytes arrived or a read failed.
  static Bytes read_bytes(SerialTransport& transport, std::size_t count) {
    Bytes got;
    std::array<std::uint8_t, 64> buffer{};
    for (int i = 0; i < 200 && got.size() < count; ++i) {
      auto n = transport.read(buffer, 1000 * kMs);
      EXPECT_TRUE(n) << n.error().message;
      if (!n) break;
      got.insert(got.end(), buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(*n));
    }
    return got;
  }
  // The port as a second program sees it: its termios and serial_struct.
  static termios port_termios() {
    termios tio{};
    const int fd = ::open("/dev/ttyUSB0", O_RDWR | O_NOCTTY | O_NONBLOCK);
    EXPECT_GE(fd, 0);
    EXPECT_EQ(::tcgetattr(fd, &tio), 0);
    ::close(fd);
    return tio;
  }
  // The line speed as the kernel holds it. Rates above 460800 are set by libserialport 0.1.1
  // through termios2 (BOTHER + c_ospeed), which tcgetattr cannot show; TCGETS2 can. termios2 and
  // <termios.h> cannot be included together, hence the kernel layout spelled out here.
  struct KernelTermios2 {
    tcflag_t c_iflag, c_oflag, c_cflag, c_lflag;
    cc_t c_line;
    cc_t c_cc[19];
    speed_t c_ispeed, c_ospeed;
  };
  static speed_t port_speed() {
    static_assert(sizeof(KernelTermios2) == 44);
    KernelTermios2 tio{};
    const int fd = ::open("/dev/ttyUSB0", O_RDWR | O_NOCTTY | O_NONBLOCK);
    EXPECT_GE(fd, 0);
    EXPECT_EQ(::ioctl(fd, _IOR('T', 0x2A, KernelTermios2), &tio), 0);  // TCGETS2
    ::close(fd);
    return tio.c_ospeed;
  }
  static serial_struct port_serial() {
    serial_struct serial{};
    const int fd = ::open("/dev/ttyUSB0", O_RDWR | O_NOCTTY | O_NONBLOCK);
    EXPECT_GE(fd, 0);
    EXPECT_EQ(::ioctl(fd, TIOCGSERIAL, &serial), 0);
    ::close(fd);
    return serial;
  }

  int device_ = -1;
};

TEST_F(SerialTransportUmockdev, EnumerationReportsTheUsbIdentityAndBluetooth) {
  auto ports = list_serial_ports();
  ASSERT_TRUE(ports) << ports.error().message;
  ASSERT_EQ(ports->size(), 2u);
  const PortInfo& rfcomm = (*ports)[0];
  const PortInfo& ftdi = (*ports)[1];
  EXPECT_EQ(rfcomm.port, "/dev/rfcomm0");
  EXPECT_EQ(rfcomm.bus, PortInfo::Bus::kBluetooth);
  EXPECT_EQ(rfcomm.usb_vid, 0u);
  EXPECT_EQ(ftdi.port, "/dev/ttyUSB0");
  EXPECT_EQ(ftdi.kind, PortInfo::Kind::kSerial);
  EXPECT_EQ(ftdi.bus, PortInfo::Bus::kUsb);
  EXPECT_EQ(ftdi.usb_vid, 0x0403);
  EXPECT_EQ(ftdi.usb_pid, 0xd388);
  EXPECT_EQ(ftdi.usb_serial, "XSUAB12C");
  EXPECT_EQ(ftdi.usb_product, "MTi USB Converter");
  EXPECT_EQ(ftdi.usb_manufacturer, "Xsens");
  EXPECT_EQ(ftdi.usb_bus, 1);
  EXPECT_EQ(ftdi.usb_address, 3);
  EXPECT_EQ(ftdi.description, "MTi USB Converter - XSUAB12C");
  EXPECT_TRUE(ftdi.same_device_as.empty());
}

TEST_F(SerialTransportUmockdev, OpensRaw8N1WithLowLatency) {
  auto opened = SerialTransport::open("/dev/ttyUSB0");
  ASSERT_TRUE(opened) << opened.error().message;
  SerialTransport& port = **opened;
  EXPECT_EQ(port.describe(), "/dev/ttyUSB0");
  EXPECT_EQ(port.device_path(), "/dev/ttyUSB0");
  EXPECT_EQ(port.baud(), 115200u);

  const termios tio = port_termios();
  EXPECT_EQ(cfgetospeed(&tio), B115200);
  EXPECT_EQ(cfgetispeed(&tio), B115200);
  EXPECT_EQ(port_speed(), 115200u);
  EXPECT_EQ(tio.c_cflag & CSIZE, static_cast<tcflag_t>(CS8));
  EXPECT_EQ(tio.c_cflag & PARENB, 0u);
  EXPECT_EQ(tio.c_cflag & CSTOPB, 0u);
  EXPECT_EQ(tio.c_cflag & CRTSCTS, 0u);
  EXPECT_EQ(tio.c_iflag & (IXON | IXOFF), 0u);
  EXPECT_EQ(tio.c_lflag & (ICANON | ECHO), 0u) << "raw: no line discipline editing";

  EXPECT_EQ(port.low_latency(), LowLatency::kEnabled) << port.low_latency_detail();
  EXPECT_NE(port_serial().flags & ASYNC_LOW_LATENCY, 0) << "ASYNC_LOW_LATENCY set on the port";
}

TEST_F(SerialTransportUmockdev, WritesAndReadsWithTimeout) {
  auto opened = SerialTransport::open("/dev/ttyUSB0");
  ASSERT_TRUE(opened) << opened.error().message;
  SerialTransport& port = **opened;

  const Bytes go_to_config = {0xFA, 0xFF, 0x30, 0x00, 0xD1};
  ASSERT_TRUE(port.write(go_to_config));
  EXPECT_EQ(device_receives(go_to_config.size()), go_to_config);

  std::array<std::uint8_t, 64> buffer{};
  auto nothing = port.read(buffer, 20 * kMs);
  ASSERT_TRUE(nothing) << nothing.error().message;
  EXPECT_EQ(*nothing, 0u) << "no bytes: the read times out with 0";
  auto immediate = port.read(buffer, 0);
  ASSERT_TRUE(immediate) << immediate.error().message;
  EXPECT_EQ(*immediate, 0u);

  const Bytes ack = {0xFA, 0xFF, 0x31, 0x00, 0xD0};
  device_sends(ack);
  EXPECT_EQ(read_bytes(port, ack.size()), ack);

  Bytes burst(300);
  for (std::size_t i = 0; i < burst.size(); ++i) burst[i] = static_cast<std::uint8_t>(i);
  device_sends(burst);
  EXPECT_EQ(read_bytes(port, burst.size()), burst) << "a burst longer than the buffer arrives whole, in order";

  Bytes big(5000, 0x5A);
  ASSERT_TRUE(port.write(big));
  EXPECT_EQ(device_receives(big.size()), big);
}

TEST_F(SerialTransportUmockdev, OpenPortChoosesLibserialportForARealTty) {
  auto opened = open_port("/dev/ttyUSB0", 921600);
  ASSERT_TRUE(opened) << opened.error().message;
  EXPECT_NE(dynamic_cast<SerialTransport*>(opened->transport.get()), nullptr) << opened->note;
  EXPECT_EQ(opened->note, "/dev/ttyUSB0: serial, 921600 8N1, low latency enabled");
  EXPECT_EQ(port_speed(), 921600u);
}

TEST_F(SerialTransportUmockdev, ChangesBaudAndRejectsZero) {
  auto opened = SerialTransport::open("/dev/ttyUSB0", {.baud = 460800, .low_latency = false, .write_timeout_ns = kMs});
  ASSERT_TRUE(opened) << opened.error().message;
  SerialTransport& port = **opened;
  EXPECT_EQ(port.low_latency(), LowLatency::kNotRequested);
  EXPECT_EQ(port_serial().flags & ASYNC_LOW_LATENCY, 0) << "not touched unless asked";
  EXPECT_EQ(port_speed(), 460800u);
  ASSERT_TRUE(port.set_baud(921600));
  EXPECT_EQ(port_speed(), 921600u);
  const termios tio = port_termios();
  EXPECT_EQ(tio.c_cflag & CSIZE, static_cast<tcflag_t>(CS8)) << "still 8N1 after the change";
  EXPECT_EQ(tio.c_cflag & (PARENB | CSTOPB | CRTSCTS), 0u);
  ASSERT_TRUE(port.set_baud(2000000)) << "MTi-1/600 UART rates (xbus.md §5)";
  EXPECT_EQ(port_speed(), 2000000u);
  EXPECT_EQ(port.baud(), 2000000u);
  auto zero = port.set_baud(0);
  ASSERT_FALSE(zero);
  EXPECT_EQ(zero.error().code, Errc::kInvalidArgument);
  EXPECT_EQ(port.baud(), 2000000u);
}

TEST_F(SerialTransportUmockdev, FlushDiscardsWhatArrivedButWasNotRead) {
  auto opened = SerialTransport::open("/dev/ttyUSB0");
  ASSERT_TRUE(opened) << opened.error().message;
  SerialTransport& port = **opened;
  device_sends({1, 2, 3, 4});
  // Wait until the pty has moved the bytes to the port's input queue.
  const int probe = ::open("/dev/ttyUSB0", O_RDWR | O_NOCTTY | O_NONBLOCK);
  ASSERT_GE(probe, 0);
  int queued = 0;
  for (int i = 0; i < 200 && queued < 4; ++i) {
    ASSERT_EQ(::ioctl(probe, FIONREAD, &queued), 0);
    if (queued < 4) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(queued, 4);
  port.flush_input();
  ASSERT_EQ(::ioctl(probe, FIONREAD, &queued), 0);
  EXPECT_EQ(queued, 0);
  ::close(probe);
  device_sends({9});
  EXPECT_EQ(read_bytes(port, 1), Bytes({9})) << "only what came after the flush";
}

TEST_F(SerialTransportUmockdev, OpensThroughAByIdSymlink) {
  const std::filesystem::path by_id = std::filesystem::path(root_dir()) / "dev/serial/by-id";
  std::filesystem::create_directories(by_id);
  std::filesystem::create_symlink("../../ttyUSB0", by_id / "usb-Xsens_MTi_USB_Converter_XSUAB12C-if00-port0");
  const std::string link = "/dev/serial/by-id/usb-Xsens_MTi_USB_Converter_XSUAB12C-if00-port0";
  EXPECT_EQ(resolve_device_path(link), "/dev/ttyUSB0");
  auto opened = SerialTransport::open(link);
  ASSERT_TRUE(opened) << opened.error().message;
  EXPECT_EQ((*opened)->describe(), link) << "messages use the name the user wrote";
  EXPECT_EQ((*opened)->device_path(), "/dev/ttyUSB0");
  ASSERT_TRUE((*opened)->write(Bytes{0x42}));
  EXPECT_EQ(device_receives(1), Bytes({0x42}));
}

TEST_F(SerialTransportUmockdev, LowLatencyRefusedOrDroppedIsReportedNotFatal) {
  ::setenv("GAITD_SHIM_SERIAL_STRUCT", "none", 1);
  {
    auto opened = SerialTransport::open("/dev/ttyUSB0");
    ASSERT_TRUE(opened) << opened.error().message;
    EXPECT_EQ((*opened)->low_latency(), LowLatency::kUnsupported);
    EXPECT_NE((*opened)->low_latency_detail().find("TIOCGSERIAL"), std::string::npos)
        << (*opened)->low_latency_detail();
    ASSERT_TRUE((*opened)->write(Bytes{1}));
    EXPECT_EQ(device_receives(1), Bytes({1})) << "the port works without low latency";
  }
  ::setenv("GAITD_SHIM_SERIAL_STRUCT", "drop", 1);
  auto opened = SerialTransport::open("/dev/ttyUSB0");
  ASSERT_TRUE(opened) << opened.error().message;
  EXPECT_EQ((*opened)->low_latency(), LowLatency::kUnsupported);
  EXPECT_NE((*opened)->low_latency_detail().find("did not keep"), std::string::npos) << (*opened)->low_latency_detail();
}

TEST_F(SerialTransportUmockdev, UnplugReadsAsClosed) {
  auto opened = SerialTransport::open("/dev/ttyUSB0");
  ASSERT_TRUE(opened) << opened.error().message;
  SerialTransport& port = **opened;
  device_sends({7});
  EXPECT_EQ(read_bytes(port, 1), Bytes({7}));
  // Unplugging removes the device and hangs up its tty. umockdev 0.17 never closes the pty
  // master it created (not on removal, not on test-bed disposal), so closing it here is the hang-up.
  umockdev_testbed_remove_device(testbed_, kTtySysfs);
  ASSERT_EQ(::close(device_), 0);
  device_ = -1;
  std::array<std::uint8_t, 16> buffer{};
  auto gone = port.read(buffer, 1000 * kMs);
  ASSERT_FALSE(gone);
  EXPECT_EQ(gone.error().code, Errc::kClosed) << gone.error().message;
  EXPECT_NE(gone.error().message.find("/dev/ttyUSB0"), std::string::npos) << gone.error().message;
  auto write = port.write(Bytes{1, 2});
  ASSERT_FALSE(write);
  EXPECT_EQ(write.error().code, Errc::kClosed) << write.error().message;

  auto reopen = SerialTransport::open("/dev/ttyUSB0");
  ASSERT_FALSE(reopen);
  EXPECT_EQ(reopen.error().code, Errc::kNotFound) << reopen.error().message;
}

TEST_F(SerialTransportUmockdev, ErrorsNameThePort) {
  auto missing = SerialTransport::open("/dev/ttyUSB7");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, Errc::kNotFound);
  EXPECT_NE(missing.error().message.find("/dev/ttyUSB7"), std::string::npos) << missing.error().message;

  auto bad_baud = SerialTransport::open("/dev/ttyUSB0", {.baud = 0, .low_latency = true, .write_timeout_ns = kMs});
  ASSERT_FALSE(bad_baud);
  EXPECT_EQ(bad_baud.error().code, Errc::kInvalidArgument);

  // /dev/null exists but is no tty the kernel's tty class knows.
  auto not_serial = SerialTransport::open("/dev/null");
  ASSERT_FALSE(not_serial);
  EXPECT_EQ(not_serial.error().code, Errc::kUnsupported) << not_serial.error().message;
}

}  // namespace
}  // namespace gaitd::drivers
