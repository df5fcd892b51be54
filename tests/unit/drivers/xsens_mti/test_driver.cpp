// XsensDriver ↔ XsensEmulator in memory on a ManualClock: handshakes (fresh power-up, already
// streaming, GoToConfig ignored until Reset), legacy and MTData2 streams equal to the emulator's
// ground truth, baud detection, and bounded failures that name the port.
#include <atomic>
#include <gtest/gtest.h>

#include "drivers/registry.hpp"
#include "drivers/xsens_mti/driver.hpp"
#include "drivers/xsens_mti/emulator.hpp"
#include "sim_link.hpp"
#include "xsens_test_util.hpp"

namespace gaitd::drivers::xsens {
namespace {

using namespace test;  // NOLINT(google-build-using-namespace)

constexpr std::int64_t kSecond = 1'000'000'000;

class StoppingSink : public RecordingSink {
 public:
  explicit StoppingSink(std::size_t limit) : limit_(limit) {}
  void on_sample(const core::RawSample& sample) override {
    RecordingSink::on_sample(sample);
    if (samples.size() >= limit_) stop.store(true);
  }
  std::atomic<bool> stop{false};

 private:
  std::size_t limit_;
};

struct Rig {
  explicit Rig(EmulatorConfig config, XsensEmulatorOptions options = {}, std::uint32_t device_baud = 115200) {
    options.on_sent = [this](const SentSample& s) { truth.push_back(s); };
    std::string why;
    emulator = XsensEmulator::create(config, std::move(options), &why);
    EXPECT_NE(emulator, nullptr) << why;
    link = std::make_unique<SimLink>(*emulator, clock, device_baud);
  }
  core::ManualClock clock{0};
  std::unique_ptr<XsensEmulator> emulator;
  std::unique_ptr<SimLink> link;
  std::vector<SentSample> truth;
};

// Every emitted sample equals, in order, a contiguous run of what the emulator sent.
void expect_matches_truth(const std::vector<core::RawSample>& samples, const std::vector<SentSample>& truth) {
  ASSERT_FALSE(samples.empty());
  std::size_t j = 0;
  while (j < truth.size() && !(truth[j].acc == samples[0].acc && truth[j].counter == (samples[0].counter & 0xFFFF)))
    ++j;
  ASSERT_LT(j, truth.size()) << "first sample not among the sent ones";
  for (std::size_t i = 0; i < samples.size(); ++i, ++j) {
    ASSERT_LT(j, truth.size());
    EXPECT_EQ(samples[i].acc, truth[j].acc) << i;
    EXPECT_EQ(samples[i].counter & 0xFFFF, truth[j].counter) << i;
    if (truth[j].has_gyro) {
      EXPECT_EQ(samples[i].gyro, truth[j].gyro) << i;
    }
    if (truth[j].has_mag) {
      EXPECT_EQ(samples[i].mag, truth[j].mag) << i;
    }
    EXPECT_EQ((samples[i].flags & core::kMagValid) != 0, truth[j].has_mag) << i;
  }
}

TEST(XsensDriver, Mti100HandshakeAfterPowerUpStreams400Hz) {
  EmulatorConfig ec;
  ec.model = "mti-100";
  ec.scenario = "paper:exp2";
  Rig rig(ec);
  DeviceConfig dc;
  dc.driver = "xsens-mti";
  StoppingSink sink(800);
  XsensDriver driver(dc, sink, rig.clock);
  auto started = driver.start(*rig.link);
  ASSERT_TRUE(started) << started.error().message;
  EXPECT_FALSE(driver.used_reset());
  EXPECT_LT(rig.clock.now_ns(), kSecond);
  auto streamed = driver.stream(*rig.link, sink.stop);
  ASSERT_TRUE(streamed) << streamed.error().message;
  ASSERT_GE(sink.samples.size(), 800u);
  const core::StreamInfo& info = sink.streams.back();
  EXPECT_EQ(info.name, device_name(rig.emulator->device_id()) + "/acc");
  EXPECT_EQ(info.accel.rate_hz, 400.0);
  EXPECT_EQ(driver.session().device().product, "MTi-100-2A5G4");
  EXPECT_EQ(driver.session().device().firmware, "1.8.2");
  EXPECT_EQ(driver.session().device().hardware, "2.0");
  for (std::size_t i = 0; i < sink.samples.size(); ++i) {
    EXPECT_DOUBLE_EQ(sink.samples[i].t, 0.0025 * double(i));
    EXPECT_EQ(sink.samples[i].counter, i);
    EXPECT_EQ(sink.samples[i].lost_before, 0u);
    EXPECT_NE(sink.samples[i].flags & core::kGyroValid, 0u);
  }
  expect_matches_truth(sink.samples, rig.truth);
  // The magnetometer runs at 100 Hz: in every fourth message.
  std::size_t with_mag = 0;
  for (const auto& s : sink.samples) with_mag += (s.flags & core::kMagValid) != 0;
  EXPECT_EQ(with_mag, sink.samples.size() / 4);
  EXPECT_EQ(driver.session().stats().rejected_bytes, 0u);
}

TEST(XsensDriver, LegacyMtiAt120HzViaSetPeriod) {
  EmulatorConfig ec;
  ec.model = "mti-legacy";
  ec.scenario = "paper:exp1";
  Rig rig(ec);
  DeviceConfig dc;
  dc.rate_hz = 120;
  StoppingSink sink(360);
  XsensDriver driver(dc, sink, rig.clock);
  auto started = driver.start(*rig.link);
  ASSERT_TRUE(started) << started.error().message;
  EXPECT_EQ(driver.xsens_session().period(), 960);
  EXPECT_EQ(driver.xsens_session().output_kind(), OutputKind::kLegacy);
  ASSERT_TRUE(driver.stream(*rig.link, sink.stop));
  ASSERT_GE(sink.samples.size(), 360u);
  EXPECT_EQ(sink.streams.back().accel.rate_hz, 120.0);
  EXPECT_EQ(sink.streams.back().accel.model, "ADXL206");
  EXPECT_EQ(driver.session().device().firmware, "2.8.1");
  for (std::size_t i = 0; i < sink.samples.size(); ++i) EXPECT_DOUBLE_EQ(sink.samples[i].t, double(i) / 120.0);
  expect_matches_truth(sink.samples, rig.truth);
  // The legacy MTi has no ReqHardwareVersion: the driver carried on after its Error 0x04.
  EXPECT_EQ(driver.session().stats().device_errors, 1u);
}

TEST(XsensDriver, DeviceAlreadyStreaming) {
  EmulatorConfig ec;
  ec.model = "mti-100";
  ec.scenario = "static";
  XsensEmulatorOptions options;
  options.start_in_measurement = true;
  Rig rig(ec, options);
  std::vector<std::uint8_t> ignored;
  rig.emulator->advance(0, ignored);  // powered up long before the driver opens the port
  rig.clock.set(3 * kSecond);
  DeviceConfig dc;
  dc.rate_hz = 100;
  StoppingSink sink(100);
  XsensDriver driver(dc, sink, rig.clock);
  auto started = driver.start(*rig.link);
  ASSERT_TRUE(started) << started.error().message;
  // The old stream (IMU defaults: DeltaV, no Acceleration) reached the session after GoToConfig and was not decoded.
  EXPECT_GT(driver.xsens_session().frames_ignored_in_config(), 0u);
  EXPECT_TRUE(sink.samples.empty());
  ASSERT_TRUE(driver.stream(*rig.link, sink.stop));
  EXPECT_EQ(sink.samples.front().counter, 0u);
  EXPECT_DOUBLE_EQ(sink.samples.front().t, 0.0);
  expect_matches_truth(sink.samples, rig.truth);
}

TEST(XsensDriver, GoToConfigIgnoredUntilReset) {
  EmulatorConfig ec;
  ec.model = "mti-100";
  ec.scenario = "static";
  XsensEmulatorOptions options;
  options.start_in_measurement = true;
  options.ignore_goto_config_until_reset = true;
  options.boot_ns = 1'700'000'000;  // acked about 1.7 s after the Reset (xbus.md §5 field report)
  Rig rig(ec, options);
  DeviceConfig dc;
  StoppingSink sink(40);
  XsensDriver driver(dc, sink, rig.clock);
  auto started = driver.start(*rig.link);
  ASSERT_TRUE(started) << started.error().message;
  EXPECT_TRUE(driver.used_reset());
  EXPECT_LT(rig.clock.now_ns(), 5 * kSecond);
  ASSERT_TRUE(driver.stream(*rig.link, sink.stop));
  expect_matches_truth(sink.samples, rig.truth);
}

TEST(XsensDriver, DetectsTheBaudRate) {
  EmulatorConfig ec;
  ec.model = "mti-legacy";
  ec.scenario = "static";
  Rig rig(ec, {}, 460800);
  DeviceConfig dc;  // baud = 0: detect
  StoppingSink sink(20);
  XsensDriver driver(dc, sink, rig.clock);
  auto started = driver.start(*rig.link);
  ASSERT_TRUE(started) << started.error().message;
  EXPECT_EQ(driver.baud(), 460800u);
  EXPECT_EQ(rig.link->baud_changes, (std::vector<std::uint32_t>{115200, 460800}));
  ASSERT_TRUE(driver.stream(*rig.link, sink.stop));
  expect_matches_truth(sink.samples, rig.truth);
}

TEST(XsensDriver, SilentPortFailsInBoundedTimeNamingIt) {
  for (std::uint32_t baud : {0u, 115200u}) {
    core::ManualClock clock(0);
    DeadLink link(clock, false);
    DeviceConfig dc;
    dc.baud = baud;
    RecordingSink sink;
    XsensDriver driver(dc, sink, clock);
    auto started = driver.start(link);
    ASSERT_FALSE(started);
    EXPECT_EQ(started.error().code, Errc::kTimeout);
    EXPECT_NE(started.error().message.find("/dev/ttyUSB-silent"), std::string::npos) << started.error().message;
    EXPECT_NE(started.error().message.find(baud == 0 ? "no valid Xbus frame" : "GoToConfigAck"), std::string::npos)
        << started.error().message;
    EXPECT_LE(clock.now_ns(), 5 * kSecond) << started.error().message;
  }
}

TEST(XsensDriver, BabblingPortFailsInBoundedTimeNamingIt) {
  core::ManualClock clock(0);
  DeadLink link(clock, true);
  DeviceConfig dc;
  RecordingSink sink;
  XsensDriver driver(dc, sink, clock);
  auto started = driver.start(link);
  ASSERT_FALSE(started);
  EXPECT_EQ(started.error().code, Errc::kTimeout);
  EXPECT_NE(started.error().message.find("/dev/ttyUSB-babble"), std::string::npos) << started.error().message;
  EXPECT_GT(driver.session().stats().rejected_bytes, 1000u);
  EXPECT_LE(clock.now_ns(), 5 * kSecond);
}

TEST(XsensDriver, DeviceErrorIsReportedByName) {
  EmulatorConfig ec;
  ec.model = "mti-legacy";
  ec.scenario = "static";
  Rig rig(ec);
  DeviceConfig dc;
  dc.family["output"] = std::string("mtdata2");  // a legacy MTi does not know SetOutputConfiguration
  RecordingSink sink;
  XsensDriver driver(dc, sink, rig.clock);
  auto started = driver.start(*rig.link);
  ASSERT_FALSE(started);
  EXPECT_EQ(started.error().code, Errc::kProtocol);
  EXPECT_NE(started.error().message.find("Error 0x04 (invalid / unimplemented message)"), std::string::npos)
      << started.error().message;
  EXPECT_NE(started.error().message.find("sim:xsens"), std::string::npos);
}

TEST(XsensDriver, AutoFallsBackToLegacyWhenMtData2IsUnknown) {
  EmulatorConfig ec;
  ec.model = "mti-legacy";
  ec.scenario = "static";
  ec.serial = "01700123";  // an ID that looks modern: only the device's answer tells
  Rig rig(ec);
  DeviceConfig dc;
  StoppingSink sink(10);
  XsensDriver driver(dc, sink, rig.clock);
  auto started = driver.start(*rig.link);
  ASSERT_TRUE(started) << started.error().message;
  EXPECT_EQ(driver.xsens_session().output_kind(), OutputKind::kLegacy);
  ASSERT_TRUE(driver.stream(*rig.link, sink.stop));
  EXPECT_EQ(sink.streams.back().name, "mti-01700123/acc");
}

TEST(XsensDriver, InvalidRatesAreRejectedByName) {
  for (const char* model : {"mti-100", "mti-legacy"}) {
    EmulatorConfig ec;
    ec.model = model;
    ec.scenario = "static";
    Rig rig(ec);
    DeviceConfig dc;
    dc.rate_hz = std::string(model) == "mti-100" ? 120 : 1000;
    RecordingSink sink;
    XsensDriver driver(dc, sink, rig.clock);
    auto started = driver.start(*rig.link);
    ASSERT_FALSE(started) << model;
    EXPECT_EQ(started.error().code, Errc::kInvalidArgument);
    EXPECT_NE(started.error().message.find("rate"), std::string::npos) << started.error().message;
  }
}

TEST(XsensDriver, StreamReportsVanishedAndSilentDevices) {
  {
    EmulatorConfig ec;
    ec.scenario = "static";
    ec.faults.disconnect_at_s = 2.0;
    Rig rig(ec);
    StoppingSink sink(1'000'000);
    XsensDriver driver(DeviceConfig{}, sink, rig.clock);
    ASSERT_TRUE(driver.start(*rig.link));
    auto streamed = driver.stream(*rig.link, sink.stop);
    ASSERT_FALSE(streamed);
    EXPECT_EQ(streamed.error().code, Errc::kClosed);
    EXPECT_NE(streamed.error().message.find("sim:xsens"), std::string::npos);
    EXPECT_GT(sink.samples.size(), 400u);
  }
  {
    EmulatorConfig ec;
    ec.scenario = "static";
    ec.faults.stall_at_s = 2.0;
    ec.faults.stall_for_s = 5.0;
    Rig rig(ec);
    StoppingSink sink(1'000'000);
    XsensDriver driver(DeviceConfig{}, sink, rig.clock);
    ASSERT_TRUE(driver.start(*rig.link));
    auto streamed = driver.stream(*rig.link, sink.stop);
    ASSERT_FALSE(streamed);
    EXPECT_EQ(streamed.error().code, Errc::kTimeout);
    EXPECT_LT(rig.clock.now_ns(), 4 * kSecond);  // 1 s of silence is enough
  }
}

TEST(XsensDriver, UnknownConfigurationValuesNameTheKey) {
  core::ManualClock clock(0);
  DeadLink link(clock, false);
  RecordingSink sink;
  DeviceConfig dc;
  dc.sensors = {"acc", "baro"};
  auto started = XsensDriver(dc, sink, clock).start(link);
  ASSERT_FALSE(started);
  EXPECT_NE(started.error().message.find("sensors"), std::string::npos);
  dc.sensors.clear();
  dc.family["output"] = std::string("nmea");
  started = XsensDriver(dc, sink, clock).start(link);
  ASSERT_FALSE(started);
  EXPECT_NE(started.error().message.find("output"), std::string::npos);
}

TEST(XsensFactory, RegisteredWithItsUsbIds) {
  const DriverFactory* f = find_driver("xsens-mti");
  ASSERT_NE(f, nullptr);
  EXPECT_TRUE(f->claims_usb(0x2639, 0x0017));   // MTi-G-700 (xsens_mt)
  EXPECT_TRUE(f->claims_usb(0x2639, 0x0300));   // MTi-1/600 development board (FTDI-based)
  EXPECT_FALSE(f->claims_usb(0x2639, 0x0100));  // body pack
  EXPECT_TRUE(f->claims_usb(0x0403, 0xD388));
  EXPECT_TRUE(f->claims_usb(0x0403, 0xD38F));
  EXPECT_FALSE(f->claims_usb(0x0403, 0xD390));
  EXPECT_FALSE(f->claims_usb(0x0403, 0x6001));  // a generic FTDI cable
  EmulatorConfig ec;
  ec.model = "mti-legacy";
  EXPECT_TRUE(f->make_emulator(ec).has_value());
  ec.model = "mti-9000";
  auto unknown = f->make_emulator(ec);
  ASSERT_FALSE(unknown.has_value());
  EXPECT_NE(unknown.error().message.find("mti-9000"), std::string::npos) << unknown.error().message;
  RecordingSink sink;
  EXPECT_NE(f->make_session(sink, {}), nullptr);
}

}  // namespace
}  // namespace gaitd::drivers::xsens
