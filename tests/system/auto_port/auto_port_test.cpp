// Issue 4 §1, `port = "auto"` end to end: a real gaitd process under umockdev sees an Xsens USB-serial
// cable (FTDI 0403:d388, tests/data/umockdev/ftdi_ttyusb.umockdev) as /dev/ttyUSB0, picks it by its
// VID:PID, probes it with the driver's handshake — answered by the Xsens emulator on the pty master
// umockdev backs the tty with — and streams. Unplugged (the device removed from sysfs and its tty
// hung up), the device is reported lost and the rescans find nothing; plugged in again (a new pty),
// the next rescan finds it and the device streams again. Nothing here is a mock of gaitd's code:
// libserialport enumerates umockdev's sysfs, opens the tty and drives the line as on a lab PC.
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <unistd.h>

#include "core/clock.hpp"
#include "drivers/emulator_host.hpp"
#include "drivers/transport/pty_transport.hpp"
#include "drivers/xsens_mti/emulator.hpp"
#include "tests/device/transport/umockdev_support.hpp"
#include "tests/system/support/system_support.hpp"

namespace gaitd::system_test {
namespace {

constexpr const char* kInterface = "/sys/devices/pci0000:00/0000:00:14.0/usb1/1-2/1-2:1.0";

class AutoPort : public gaitd::testing::UmockdevTest {
 protected:
  // Plugs the cable in as `tty`: the sysfs devices, and an MTi behind the pty umockdev creates for
  // the tty. The first time the whole description (hub, cable, a Bluetooth rfcomm port); again
  // only the cable's usb-serial port and tty, under a new name — umockdev 0.17 cannot create a
  // device node twice, and a kernel may well give a replugged cable the next ttyUSB number.
  void plug(const std::string& tty) {
    if (tty == "ttyUSB0") {
      ASSERT_NO_FATAL_FAILURE(add_devices("ftdi_ttyusb.umockdev"));
    } else {
      std::ifstream in(data_file("ftdi_ttyusb.umockdev"));
      std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      const auto end = text.find("\nP: /devices/pci0000:00/0000:00:14.0/usb1/1-2/1-2:1.0\n");
      ASSERT_NE(end, std::string::npos);
      text.resize(end + 1);                     // the tty and its usb-serial port
      const std::string minor = tty.substr(6);  // ttyUSBn is char 188:n
      for (auto [from, to] : {std::pair<std::string, std::string>{"ttyUSB0", tty},
                              {"MINOR=0", "MINOR=" + minor},
                              {"dev=188:0", "dev=188:" + minor}})
        for (auto at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size()))
          text.replace(at, from.size(), to);
      ASSERT_NO_FATAL_FAILURE(add_devices_from_string(text));
    }
    const std::string node = "/dev/" + tty;
    master_ = umockdev_testbed_get_dev_fd(testbed_, node.c_str());
    ASSERT_GE(master_, 0) << "umockdev gave no pty master for " << node;
    // A cable stays plugged in when the host closes its tty, but a pty master reads EIO (hang-up)
    // once its slave has been closed, until it is opened again — and the emulator host takes that
    // for the device leaving. An idle slave descriptor, opened before the emulator starts, keeps
    // the device up across gaitd's probes, as EmulatorHost::start_pty does (opened after it, the
    // replugged device was lost in one fresh-clone run).
    keepalive_ = ::open(node.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC);
    ASSERT_GE(keepalive_, 0) << "opening " << node << ": " << std::strerror(errno);
    drivers::EmulatorConfig config;
    config.model = "mti-100";
    config.scenario = "paper";
    config.rate_hz = 100;
    std::string why;
    auto emulator = drivers::xsens::XsensEmulator::create(config, {}, &why);
    ASSERT_NE(emulator, nullptr) << why;
    // The host owns a duplicate: umockdev keeps its own descriptor until unplug() closes it.
    const int fd = ::fcntl(master_, F_DUPFD_CLOEXEC, 0);
    ASSERT_GE(fd, 0);
    device_ = drivers::EmulatorHost::start_on(std::move(emulator),
                                              std::make_unique<drivers::PtyTransport>(fd, "umockdev master of " + node),
                                              core::SteadyClock::instance());
    tty_ = tty;
  }
  // Unplugs it: its usb-serial port (and tty) leave sysfs. umockdev 0.17 never closes the pty
  // master it created, so closing every descriptor of it here is the hang-up the driver sees.
  void unplug() {
    umockdev_testbed_remove_device(testbed_, (std::string(kInterface) + "/" + tty_).c_str());
    device_.reset();
    for (int* fd : {&master_, &keepalive_}) {
      if (*fd >= 0) ::close(*fd);
      *fd = -1;
    }
  }
  void TearDown() override {
    gaitd_.reset();
    device_.reset();
    for (int fd : {master_, keepalive_})
      if (fd >= 0) ::close(fd);
    UmockdevTest::TearDown();
  }

  // Reads DEVICE lines for "mti-auto" until one has `state` (and `port`, when given).
  std::optional<Json> wait_for_state(LineClient& c, const std::string& state, const std::string& port = {},
                                     std::chrono::seconds timeout = std::chrono::seconds(30)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      auto j = c.read_class(
          "DEVICE", std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()));
      if (!j) return std::nullopt;
      seen_.push_back(j->dump());
      if ((*j)["device"] != "mti-auto" || (*j)["state"] != state) continue;
      if (!port.empty() && j->value("port", "") != port) continue;
      return j;
    }
    return std::nullopt;
  }
  std::string history() const {
    std::string out;
    for (const auto& s : seen_) out += s + "\n";
    return out;
  }

  int master_ = -1;
  int keepalive_ = -1;
  std::string tty_;
  std::unique_ptr<drivers::EmulatorHost> device_;
  std::unique_ptr<Gaitd> gaitd_;
  std::vector<std::string> seen_;
};

TEST_F(AutoPort, FindsTheXsensCableByItsUsbIdentityStreamsAndFollowsUnplugAndReplug) {
  ASSERT_NO_FATAL_FAILURE(plug("ttyUSB0"));
  const auto dir = daemon::test::unique_temp_dir("auto-port");
  std::ofstream(dir / "gaitd.toml") << "[[device]]\ndriver = \"xsens-mti\"\nname = \"mti-auto\"\nport = \"auto\"\n"
                                       "rate_hz = 100\n";
  gaitd_ = std::make_unique<Gaitd>(dir, std::vector<std::string>{"--config", (dir / "gaitd.toml").string()});
  ASSERT_TRUE(gaitd_->ready()) << gaitd_->log();
  LineClient c = gaitd_->connect();
  ASSERT_TRUE(c.request(R"({"cmd":"watch","classes":["DEVICE","SAMPLE"],"sample_decimation":10})", "WATCH"));

  // Found by VID:PID, probed by the handshake, streaming from the kernel name of the tty.
  auto streaming = wait_for_state(c, "streaming", "/dev/ttyUSB0");
  ASSERT_TRUE(streaming) << "states: " << history() << "\n" << gaitd_->log();
  EXPECT_EQ((*streaming)["driver"], "xsens-mti");
  auto sample = c.read_class("SAMPLE");
  ASSERT_TRUE(sample) << gaitd_->log();
  EXPECT_EQ((*sample)["stream"].get<std::string>().rfind("mti-auto/", 0), 0u) << sample->dump();

  // Unplugged: lost, and the rescans find no candidate while it is away.
  unplug();
  auto lost = wait_for_state(c, "lost");
  ASSERT_TRUE(lost) << "states: " << history() << "\n" << gaitd_->log();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // several back-off rounds of rescans
  LineClient q = gaitd_->connect();
  auto devices = q.request(R"({"cmd":"devices"})", "DEVICES");
  ASSERT_TRUE(devices);
  ASSERT_EQ((*devices)["devices"].size(), 1u) << devices->dump();
  EXPECT_NE((*devices)["devices"][0]["state"], "streaming") << devices->dump();

  // Plugged in again: found at the next rescan, streaming again.
  ASSERT_NO_FATAL_FAILURE(plug("ttyUSB1"));
  auto again = wait_for_state(c, "streaming", "/dev/ttyUSB1");
  ASSERT_TRUE(again) << "states: " << history() << "\n" << gaitd_->log();
  EXPECT_GE(again->value("reconnects", 0), 1) << again->dump();
  ASSERT_TRUE(c.read_class("SAMPLE")) << gaitd_->log();

  EXPECT_EQ(gaitd_->stop(), 0) << gaitd_->log();
  if (!HasFailure()) std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace gaitd::system_test
