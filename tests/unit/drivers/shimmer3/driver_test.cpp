// Shimmer3Driver against the Shimmer3Emulator in memory, in virtual time (ManualClock): the
// connect sequence of shimmer3.md §6, both firmware families and IMU generations, the lost first
// command, a silent port, a vanishing device, and samples equal to what the emulator sent.
#include "drivers/shimmer3/driver.hpp"

#include <gtest/gtest.h>
#include <numbers>
#include <random>

#include "drivers/registry.hpp"
#include "drivers/shimmer3/emulator.hpp"
#include "drivers/transport/emulated_transport.hpp"
#include "test_support.hpp"
#include "virtual_link.hpp"

namespace gaitd::drivers::shimmer3 {
namespace {

using testing::RecordingSink;
using testing::RecordingTransport;
using testing::SilentLink;
using testing::TapTransport;

constexpr std::int64_t kStartNs = 1'000'000'000'000;

std::unique_ptr<Shimmer3Emulator> make_emulator(const std::string& model, std::uint64_t seed = 5,
                                                FaultConfig faults = {}) {
  EmulatorConfig config;
  config.model = model;
  config.scenario = "paper";
  config.seed = seed;
  config.faults = faults;
  Expected<std::unique_ptr<Shimmer3Emulator>> emulator = Shimmer3Emulator::create(config);
  EXPECT_TRUE(emulator) << (emulator ? "" : emulator.error().message);
  if (!emulator) return nullptr;
  (*emulator)->record_truth(1 << 20);
  return std::move(*emulator);
}

// The emulator on an EmulatedTransport (virtual time); `emulator` stays valid while the link lives.
struct Link {
  Shimmer3Emulator* emulator = nullptr;
  std::unique_ptr<EmulatedTransport> transport;
  EmulatedTransport& operator*() { return *transport; }
};
Link make_link(std::unique_ptr<Shimmer3Emulator> emulator, core::ManualClock& clock,
               const std::string& name = "virtual:/dev/rfcomm7") {
  Link link;
  link.emulator = emulator.get();
  link.transport = std::make_unique<EmulatedTransport>(std::move(emulator), clock, name);
  return link;
}

DeviceConfig shimmer_config(double range_g = 8.0) {
  DeviceConfig config;
  config.driver = "shimmer3";
  config.port = "/dev/rfcomm7";
  config.rate_hz = 512;
  config.family["wr_range_g"] = range_g;
  return config;
}

// Streams `packets` packets through a started driver and checks every sample against the truth.
void stream_and_compare(Shimmer3Driver& driver, Transport& link, RecordingSink& sink, Shimmer3Emulator& emulator,
                        std::size_t packets, int timestamp_bytes) {
  std::atomic<bool> stop{false};
  sink.samples.clear();
  sink.stop = &stop;
  sink.stop_after = 2 * packets;
  Expected<void> streamed = driver.stream(link, stop);
  sink.stop = nullptr;  // `stop` dies with this function
  ASSERT_TRUE(streamed) << streamed.error().message;
  const int ln = sink.index_of("/accel_ln");
  const int wr = sink.index_of("/accel_wr");
  ASSERT_GE(ln, 0);
  ASSERT_GE(wr, 0);
  const auto ln_samples = sink.of(static_cast<std::size_t>(ln));
  const auto wr_samples = sink.of(static_cast<std::size_t>(wr));
  ASSERT_EQ(ln_samples.size(), packets);
  ASSERT_EQ(wr_samples.size(), packets);
  const std::vector<TruthRecord> truth = emulator.truth();
  ASSERT_GE(truth.size(), packets);
  const std::uint32_t mask = timestamp_bytes == 2 ? 0xFFFF : 0xFFFFFF;
  for (std::size_t i = 0; i < packets; ++i) {
    const TruthRecord& t = truth[i];
    ASSERT_TRUE(t.link.intact());
    EXPECT_LE(t.timestamp, mask);
    EXPECT_EQ(ln_samples[i].acc, core::Vec3(t.ln[0], t.ln[1], t.ln[2])) << i;
    EXPECT_EQ(wr_samples[i].acc, core::Vec3(t.wr[0], t.wr[1], t.wr[2])) << i;
    EXPECT_EQ(ln_samples[i].mag, core::Vec3(t.mag[0], t.mag[1], t.mag[2])) << i;
    EXPECT_EQ(ln_samples[i].lost_before, 0u);
    EXPECT_NEAR(ln_samples[i].t - ln_samples[0].t, static_cast<double>(i) * 64.0 / 32768.0, 1e-12);
  }
  EXPECT_EQ(driver.shimmer_session().stats().lost_samples, 0u);
  EXPECT_EQ(driver.shimmer_session().stats().bad_checksum, 0u);
}

TEST(Shimmer3Driver, ConnectsToLogAndStreamAndStreams) {
  core::ManualClock clock(kStartNs);
  Link rig = make_link(make_emulator("shimmer3-ls"), clock);
  Shimmer3Emulator* emulator = rig.emulator;
  RecordingTransport link(*rig);
  RecordingSink sink;
  Shimmer3Driver driver(shimmer_config(), sink, clock);
  Expected<void> started = driver.start(link);
  ASSERT_TRUE(started) << started.error().message;
  const Shimmer3Session& s = driver.shimmer_session();
  ASSERT_TRUE(s.firmware());
  EXPECT_EQ(s.device().firmware, "LogAndStream 0.16.9");
  EXPECT_EQ(s.timestamp_bytes(), 3);
  EXPECT_EQ(s.crc_bytes(), 2);
  EXPECT_EQ(s.imu(), ImuGeneration::kLsm303dlhc);
  EXPECT_TRUE(s.mac_known());
  EXPECT_EQ(s.device().id, device_id_from_mac(emulator->mac()));
  EXPECT_EQ(s.sampling_ticks(), 64);
  EXPECT_EQ(s.wr_range_code(), 2);  // ±8 g on the DLHC
  // The dummy read was lost (first command after connect, §6) and nothing else went unanswered.
  EXPECT_EQ(s.unanswered_commands(), 1u);
  ASSERT_EQ(sink.streams.size(), 2u);
  const core::StreamInfo& wr = sink.streams[static_cast<std::size_t>(sink.index_of("/accel_wr"))];
  EXPECT_EQ(wr.name, s.device().id + "/accel_wr");
  EXPECT_EQ(wr.accel.model, "LSM303DLHC");
  EXPECT_TRUE(wr.accel_cal.from_device);
  EXPECT_EQ(wr.accel_cal.sensitivity.x(), 408);
  EXPECT_DOUBLE_EQ(wr.accel.rate_hz, 512.0);
  // The host wrote the connect sequence of §6, in order.
  const std::vector<std::uint8_t>& w = link.written();
  const std::vector<std::uint8_t> expected_prefix = {0x03, 0x3F, 0x2E, 0x66, 0x03, 0x00, 0x8B, 0x02};
  ASSERT_GE(w.size(), expected_prefix.size());
  EXPECT_TRUE(std::equal(expected_prefix.begin(), expected_prefix.end(), w.begin()));
  EXPECT_EQ(w.back(), op::kStartStreaming);
  stream_and_compare(driver, link, sink, *emulator, 512, 3);
  EXPECT_EQ(driver.shimmer_session().stats().rejected_bytes, 0u);
  driver.halt(link);
  EXPECT_FALSE(driver.shimmer_session().streaming());
}

TEST(Shimmer3Driver, ConnectsToBtStreamWithTwoByteTimestamps) {
  core::ManualClock clock(kStartNs);
  Link rig = make_link(make_emulator("shimmer3-bts", 9), clock, "virtual:/dev/rfcomm2");
  Shimmer3Emulator* emulator = rig.emulator;
  EmulatedTransport& link = *rig;
  RecordingSink sink;
  Shimmer3Driver driver(shimmer_config(4.0), sink, clock);
  Expected<void> started = driver.start(link);
  ASSERT_TRUE(started) << started.error().message;
  const Shimmer3Session& s = driver.shimmer_session();
  EXPECT_EQ(s.device().firmware, "BtStream 0.7.0");
  EXPECT_EQ(s.timestamp_bytes(), 2);
  EXPECT_EQ(s.crc_bytes(), 0);
  EXPECT_FALSE(s.mac_known());
  EXPECT_EQ(s.device().id, device_id_from_source("virtual:/dev/rfcomm2"));
  // 1100 packets cross the 16-bit timestamp wrap (every 1024 packets at 64 ticks).
  stream_and_compare(driver, link, sink, *emulator, 1100, 2);
  // BtStream appends the STOP ack to the last packet (§6): halt sees it and the stream ends.
  const std::uint64_t frames = s.stats().data_frames;
  driver.halt(link);
  EXPECT_FALSE(s.streaming());
  EXPECT_GT(s.stats().data_frames, frames);
  EXPECT_EQ(s.stats().rejected_bytes, 0u);
}

TEST(Shimmer3Driver, SecondGenerationImuUsesTheAhRangeCodesAndLittleEndianMag) {
  core::ManualClock clock(kStartNs);
  Link rig = make_link(make_emulator("shimmer3-ls+imu=lsm303ahtr+first=kept", 11), clock);
  Shimmer3Emulator* emulator = rig.emulator;
  EmulatedTransport& link = *rig;
  RecordingSink sink;
  Shimmer3Driver driver(shimmer_config(8.0), sink, clock);
  Expected<void> started = driver.start(link);
  ASSERT_TRUE(started) << started.error().message;
  const Shimmer3Session& s = driver.shimmer_session();
  EXPECT_EQ(s.imu(), ImuGeneration::kLsm303ahtr);
  EXPECT_EQ(s.wr_range_code(), 3);         // ±8 g is code 3 on the LSM303AH (§1.3)
  EXPECT_EQ(s.unanswered_commands(), 0u);  // nothing lost this time
  const core::StreamInfo& wr = sink.streams[static_cast<std::size_t>(sink.index_of("/accel_wr"))];
  EXPECT_EQ(wr.accel.model, "LSM303AHTR");
  EXPECT_EQ(wr.accel_cal.sensitivity.x(), 418);
  EXPECT_DOUBLE_EQ(wr.accel.range, 8 * core::kStandardGravity);
  const core::StreamInfo& ln = sink.streams[static_cast<std::size_t>(sink.index_of("/accel_ln"))];
  EXPECT_EQ(ln.accel.model, "KXTC9-2050");
  EXPECT_EQ(ln.mag_cal.sensitivity.x(), 667);
  stream_and_compare(driver, link, sink, *emulator, 300, 3);
}

TEST(Shimmer3Driver, ReadsDeviceCalibrationAndFallsBackWhenErased) {
  for (const auto& [model, from_device] : {std::pair{"shimmer3-ls+cal=custom", true},
                                           {"shimmer3-bts+cal=custom", true},
                                           {"shimmer3-ls+cal=erased", false}}) {
    core::ManualClock clock(kStartNs);
    Link rig = make_link(make_emulator(model), clock);
    Shimmer3Emulator* emulator = rig.emulator;
    EmulatedTransport& link = *rig;
    RecordingSink sink;
    Shimmer3Driver driver(shimmer_config(), sink, clock);
    Expected<void> started = driver.start(link);
    ASSERT_TRUE(started) << model << ": " << started.error().message;
    const core::StreamInfo& ln = sink.streams[static_cast<std::size_t>(sink.index_of("/accel_ln"))];
    EXPECT_EQ(ln.accel_cal.from_device, from_device) << model;
    // Either way the host applies exactly the calibration the counts were made with.
    const core::IntrinsicCalibration physical = emulator->physical_calibration(CalSensor::kLnAccel);
    EXPECT_EQ(ln.accel_cal.offset, physical.offset) << model;
    EXPECT_EQ(ln.accel_cal.sensitivity, physical.sensitivity) << model;
    EXPECT_TRUE(ln.accel_cal.alignment.isApprox(physical.alignment)) << model;
  }
}

TEST(Shimmer3Driver, GyroWhenConfigured) {
  core::ManualClock clock(kStartNs);
  Link rig = make_link(make_emulator("shimmer3-ls"), clock);
  Shimmer3Emulator* emulator = rig.emulator;
  EmulatedTransport& link = *rig;
  RecordingSink sink;
  DeviceConfig config = shimmer_config();
  config.sensors = {"accel_ln", "accel_wr", "mag", "gyro"};
  Shimmer3Driver driver(config, sink, clock);
  ASSERT_TRUE(driver.start(link));
  std::atomic<bool> stop{false};
  sink.stop = &stop;
  sink.stop_after = 100;
  ASSERT_TRUE(driver.stream(link, stop));
  const std::vector<TruthRecord> truth = emulator->truth();
  const auto ln = sink.of(static_cast<std::size_t>(sink.index_of("/accel_ln")));
  ASSERT_FALSE(ln.empty());
  for (std::size_t i = 0; i < ln.size(); ++i) {
    ASSERT_TRUE(truth[i].has_gyro);
    EXPECT_EQ(ln[i].gyro, core::Vec3(truth[i].gyro[0], truth[i].gyro[1], truth[i].gyro[2]));
    EXPECT_EQ(ln[i].flags & core::kGyroValid, core::kGyroValid);
  }
}

TEST(Shimmer3Driver, SilentPortGivesABoundedErrorNamingThePort) {
  core::ManualClock clock(kStartNs);
  SilentLink link(clock, "/dev/rfcomm9");
  RecordingSink sink;
  Shimmer3Driver driver(shimmer_config(), sink, clock);
  Expected<void> started = driver.start(link);
  ASSERT_FALSE(started);
  EXPECT_EQ(started.error().code, Errc::kTimeout);
  EXPECT_NE(started.error().message.find("/dev/rfcomm9"), std::string::npos) << started.error().message;
  EXPECT_NE(started.error().message.find("GET_SHIMMER_VERSION"), std::string::npos) << started.error().message;
  // Dummy read (1 s) + two attempts of 5 s, nothing unbounded.
  EXPECT_LE(clock.now_ns() - kStartNs, 12'000'000'000);
}

TEST(Shimmer3Driver, StreamReportsSilenceAndVanishing) {
  {
    // The device stalls for 3 s: stream() gives up after 2 s of no data (§6 JAVA streaming timeout).
    core::ManualClock clock(kStartNs);
    FaultConfig faults;
    faults.stall_at_s = 2.0;
    faults.stall_for_s = 3.0;
    Link rig = make_link(make_emulator("shimmer3-ls", 5, faults), clock);
    EmulatedTransport& link = *rig;
    RecordingSink sink;
    Shimmer3Driver driver(shimmer_config(), sink, clock);
    ASSERT_TRUE(driver.start(link));
    std::atomic<bool> stop{false};
    Expected<void> streamed = driver.stream(link, stop);
    ASSERT_FALSE(streamed);
    EXPECT_EQ(streamed.error().code, Errc::kTimeout);
    EXPECT_NE(streamed.error().message.find("virtual:/dev/rfcomm7"), std::string::npos);
  }
  {
    core::ManualClock clock(kStartNs);
    FaultConfig faults;
    faults.disconnect_at_s = 2.0;
    Link rig = make_link(make_emulator("shimmer3-ls", 5, faults), clock);
    EmulatedTransport& link = *rig;
    RecordingSink sink;
    Shimmer3Driver driver(shimmer_config(), sink, clock);
    ASSERT_TRUE(driver.start(link));
    std::atomic<bool> stop{false};
    Expected<void> streamed = driver.stream(link, stop);
    ASSERT_FALSE(streamed);
    EXPECT_EQ(streamed.error().code, Errc::kClosed);
    EXPECT_NE(streamed.error().message.find("vanished"), std::string::npos);
    EXPECT_FALSE(sink.samples.empty());
  }
}

TEST(Shimmer3Driver, LossesFromDroppedPacketsAreCounted) {
  core::ManualClock clock(kStartNs);
  FaultConfig faults;
  faults.drop_probability = 0.05;
  faults.seed = 3;
  Link rig = make_link(make_emulator("shimmer3-ls", 5, faults), clock);
  Shimmer3Emulator* emulator = rig.emulator;
  EmulatedTransport& link = *rig;
  RecordingSink sink;
  Shimmer3Driver driver(shimmer_config(), sink, clock);
  ASSERT_TRUE(driver.start(link));
  std::atomic<bool> stop{false};
  sink.stop = &stop;
  sink.stop_after = 2000;
  ASSERT_TRUE(driver.stream(link, stop));
  const auto ln = sink.of(static_cast<std::size_t>(sink.index_of("/accel_ln")));
  std::uint64_t lost = 0;
  for (const auto& s : ln) lost += s.lost_before;
  std::uint64_t dropped = 0;
  for (const TruthRecord& t : emulator->truth()) {
    if (t.index > 0 && t.index >= ln.size() + lost) break;
    if (t.link.dropped) ++dropped;
  }
  EXPECT_GT(dropped, 0u);
  EXPECT_EQ(lost, dropped);
  // Every sample that arrived is the one that was sent at its time.
  const std::vector<TruthRecord> truth = emulator->truth();
  std::size_t k = 0;
  for (const auto& s : ln) {
    k += s.lost_before;
    ASSERT_LT(k, truth.size());
    EXPECT_EQ(s.acc, core::Vec3(truth[k].ln[0], truth[k].ln[1], truth[k].ln[2]));
    ++k;
  }
}

TEST(Shimmer3Driver, BadConfigurationNamesTheKey) {
  core::ManualClock clock(kStartNs);
  SilentLink link(clock, "/dev/rfcomm0");
  RecordingSink sink;
  DeviceConfig sensors = shimmer_config();
  sensors.sensors = {"accel_ln", "ecg"};
  Expected<void> r = Shimmer3Driver(sensors, sink, clock).start(link);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kInvalidArgument);
  EXPECT_NE(r.error().message.find("sensors"), std::string::npos);
  DeviceConfig range = shimmer_config(6.0);
  r = Shimmer3Driver(range, sink, clock).start(link);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("wr_range_g"), std::string::npos);
  DeviceConfig rate = shimmer_config();
  rate.rate_hz = 0.1;
  r = Shimmer3Driver(rate, sink, clock).start(link);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("rate_hz"), std::string::npos);
}

TEST(Shimmer3Driver, RegistryFactory) {
  const DriverFactory* factory = find_driver("shimmer3");
  ASSERT_NE(factory, nullptr);
  EXPECT_EQ(factory->name, "shimmer3");
  EXPECT_FALSE(factory->claims_usb(0x0403, 0x6010));  // the dock's FTDI does not carry the stream
  EmulatorConfig config;
  config.model = "shimmer3-bts+imu=lsm303ahtr";
  EXPECT_TRUE(factory->make_emulator(config).has_value());
  config.model = "shimmer3-xyz";
  auto unknown = factory->make_emulator(config);
  ASSERT_FALSE(unknown.has_value());
  EXPECT_NE(unknown.error().message.find("shimmer3-xyz"), std::string::npos) << unknown.error().message;
  RecordingSink sink;
  SessionOptions options;
  EXPECT_NE(factory->make_session(sink, options), nullptr);
  core::ManualClock clock;
  EXPECT_NE(factory->make_driver(shimmer_config(), sink, clock), nullptr);
}

TEST(Shimmer3Emulator, ModelStrings) {
  EXPECT_TRUE(parse_emulator_model(""));
  EXPECT_TRUE(parse_emulator_model("shimmer3-ls-0.16.9+imu=lsm303ahtr+dock=2.5+cal=erased"));
  EXPECT_EQ(parse_emulator_model("shimmer3-bts")->firmware.id, kFwBtStream);
  EXPECT_FALSE(parse_emulator_model("shimmer3-ls+imu=bmi160"));
  EXPECT_FALSE(parse_emulator_model("shimmer3-ls+dock=-1"));
  EmulatorConfig config;
  config.serial = "00:06:66:12:AB:CD";
  auto emulator = Shimmer3Emulator::create(config);
  ASSERT_TRUE(emulator);
  EXPECT_EQ((*emulator)->mac()[4], 0xAB);
  config.serial = "xyz";
  EXPECT_FALSE(Shimmer3Emulator::create(config));
  config.serial.clear();
  config.profile = "noise";
  EXPECT_TRUE(Shimmer3Emulator::create(config));
  config.profile = "no-such-variant";
  EXPECT_FALSE(Shimmer3Emulator::create(config));
}

TEST(Shimmer3Emulator, AnswersWithRealisticTimingAndUnsolicitedStatus) {
  EmulatorConfig config;
  config.model = "shimmer3-ls+first=kept+dock=0.5";
  auto created = Shimmer3Emulator::create(config);
  ASSERT_TRUE(created);
  Shimmer3Emulator& e = **created;
  std::vector<std::uint8_t> out;
  e.advance(0, out);
  const std::uint8_t version[] = {op::kGetShimmerVersion};
  e.on_host_bytes(version, 0);
  e.advance(1'000'000, out);
  EXPECT_TRUE(out.empty());  // a few ms, not instantly
  const std::int64_t at = e.next_event_ns();
  EXPECT_GE(at, 2'000'000);
  EXPECT_LE(at, 6'000'000);
  e.advance(at, out);
  EXPECT_EQ(out, (std::vector<std::uint8_t>{0xFF, 0x25, 0x03}));
  out.clear();
  e.advance(600'000'000, out);  // dock toggled at 0.5 s: FF 8A 71 <status docked>
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[0], 0xFF);
  EXPECT_EQ(out[1], 0x8A);
  EXPECT_EQ(out[2], 0x71);
  EXPECT_EQ(out[3] & 0x01, 0x01);
}

// A software Shimmer3 (first command kept, 512 Hz) told which sensors to stream and one range
// setting, then streaming `scenario` for `seconds`; its truth records everything it sent.
std::unique_ptr<Shimmer3Emulator> stream_emulator(const std::string& scenario, std::uint32_t sensors,
                                                  std::uint8_t range_op, std::uint8_t range_code, double seconds) {
  EmulatorConfig config;
  config.model = "shimmer3-ls+first=kept";
  config.scenario = scenario;
  config.profile = "noise";  // no bias
  config.rate_hz = 512;
  auto created = Shimmer3Emulator::create(config);
  EXPECT_TRUE(created);
  if (!created) return nullptr;
  std::unique_ptr<Shimmer3Emulator> e = std::move(*created);
  e->record_truth(1 << 16);
  std::vector<std::uint8_t> out;
  e->advance(0, out);
  const std::uint8_t set_sensors[] = {op::kSetSensors, static_cast<std::uint8_t>(sensors & 0xFF),
                                      static_cast<std::uint8_t>((sensors >> 8) & 0xFF),
                                      static_cast<std::uint8_t>((sensors >> 16) & 0xFF)};
  const std::uint8_t set_range[] = {range_op, range_code};
  const std::uint8_t start[] = {op::kStartStreaming};
  e->on_host_bytes(set_sensors, 0);
  e->on_host_bytes(set_range, 0);
  e->on_host_bytes(start, 0);
  for (std::int64_t t = 0; t < static_cast<std::int64_t>(seconds * 1e9); t += 10'000'000) e->advance(t, out);
  return e;
}

// The gyro channel carries the simulated body rate through the device's gyro calibration into
// counts, clipped at the range the host set (here ±250 and the default ±500 °/s). The MPU-9150's
// 256 Hz band limit lags the rate by τ·ω̇ (τ = 0.6 ms; the shank reaches 160 rad/s²), so the counts
// are compared where the rate changes by less than 0.01 rad/s per sample (a lag below 0.003 rad/s),
// which includes the fastest, clipped, part of every swing.
TEST(Shimmer3Emulator, GyroCountsCarryTheTrueRateAndClipAtTheHostsRange) {
  for (const std::uint8_t range_code : {std::uint8_t{0}, std::uint8_t{1}}) {
    SCOPED_TRACE("gyro range code " + std::to_string(range_code));
    auto emulator = stream_emulator("walk:shank:bouts=1:turns=0:lead=0.5", kSensorLnAccel | kSensorGyro,
                                    op::kSetGyroRange, range_code, 8.0);
    ASSERT_NE(emulator, nullptr);
    Shimmer3Emulator& e = *emulator;
    const auto calibrate = core::IntrinsicCalibrator::create(e.physical_calibration(CalSensor::kGyro));
    ASSERT_TRUE(calibrate);
    const double range = (250 << range_code) * std::numbers::pi / 180.0;
    const std::vector<TruthRecord> truth = e.truth();
    ASSERT_GT(truth.size(), 3000u);
    double peak = 0.0, worst = 0.0;
    int clipped = 0, compared = 0, compared_fast = 0;
    for (std::size_t k = 0; k < truth.size(); ++k) {
      const TruthRecord& t = truth[k];
      ASSERT_TRUE(t.has_gyro);
      const core::Vec3 si = (*calibrate)(core::Vec3(t.gyro[0], t.gyro[1], t.gyro[2]));
      const core::Vec3 expected = t.true_gyro.cwiseMax(-range).cwiseMin(range);
      const bool slow = k > 0 && (t.true_gyro - truth[k - 1].true_gyro).cwiseAbs().maxCoeff() < 0.01;
      if (slow) {
        worst = std::max(worst, (si - expected).cwiseAbs().maxCoeff());
        ++compared;
        compared_fast += t.true_gyro.cwiseAbs().maxCoeff() > range;
      }
      peak = std::max(peak, t.true_gyro.cwiseAbs().maxCoeff());
      clipped += t.true_gyro.cwiseAbs().maxCoeff() > range;
    }
    EXPECT_GT(peak, 4.5);  // rad/s: the shank swings faster than ±250 °/s
    EXPECT_GT(compared, 300);
    EXPECT_LT(worst, 0.012);  // ≈ 6σ of the MPU-9150's noise plus a count
    if (range_code == 0) {
      EXPECT_GT(clipped, 20);
      EXPECT_GT(compared_fast, 5);
    }
  }
}

// The wide-range accelerometer follows the range the host set, up to ±16 g: heel strikes of
// 17–35 g read as ±8 g at the default range and reach far beyond it at ±16 g.
TEST(Shimmer3Emulator, WideRangeAccelerometerFollowsTheHostsRangeUpTo16g) {
  double peak[2] = {};
  for (int i = 0; i < 2; ++i) {
    const std::uint8_t code = i == 0 ? 2 : 3;  // ±8 g, ±16 g (shimmer3.md §1.3)
    auto e =
        stream_emulator("walk:bouts=1:turns=0:strides=4:lead=0.5", kSensorWrAccel, op::kSetWrAccelRange, code, 6.0);
    ASSERT_NE(e, nullptr);
    const auto calibrate = core::IntrinsicCalibrator::create(e->physical_calibration(CalSensor::kWrAccel));
    ASSERT_TRUE(calibrate);
    const std::vector<TruthRecord> truth = e->truth();
    ASSERT_GT(truth.size(), 2000u);
    for (const TruthRecord& t : truth) {
      ASSERT_TRUE(t.has_wr);
      peak[i] = std::max(peak[i], (*calibrate)(core::Vec3(t.wr[0], t.wr[1], t.wr[2])).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LE(peak[0], 8.05 * core::kStandardGravity);
  EXPECT_GT(peak[0], 7.5 * core::kStandardGravity);
  EXPECT_GT(peak[1], 12.0 * core::kStandardGravity);
  EXPECT_LE(peak[1], 16.05 * core::kStandardGravity);
}

TEST(Shimmer3Driver, ADamagedLinkWithoutCrcDecodesTheSameHoweverTheReadsAreCut) {
  // The pty test's link (2-byte timestamps, no CRC, one bit in a thousand flipped): what the driver
  // decodes must not depend on where the operating system cut the reads.
  FaultConfig faults;
  faults.bit_flip_rate = 1e-3;
  faults.seed = 17;
  core::ManualClock clock(kStartNs);
  Link rig = make_link(make_emulator("shimmer3-bts", 33, faults), clock);
  TapTransport tap(*rig);
  RecordingSink live;
  Shimmer3Driver driver(shimmer_config(), live, clock);
  ASSERT_TRUE(driver.start(tap));
  std::atomic<bool> stop{false};
  live.stop = &stop;
  live.stop_after = 2 * 5000;
  ASSERT_TRUE(driver.stream(tap, stop));
  live.stop = nullptr;
  ASSERT_GE(live.samples.size(), 2u * 5000);
  std::mt19937 rng(11);
  for (int trial = 0; trial < 12; ++trial) {
    RecordingSink sink;
    Shimmer3Session session(sink, SessionOptions{});
    for (const TapTransport::Chunk& chunk : tap.chunks()) {
      if (!chunk.in) {
        session.on_bytes_out(chunk.bytes);
        continue;
      }
      std::size_t pos = 0;
      while (pos < chunk.bytes.size()) {
        const std::size_t n = trial == 0 ? chunk.bytes.size() : std::min<std::size_t>(chunk.bytes.size() - pos, 1 + rng() % (trial * 23));
        session.on_bytes_in(std::span<const std::uint8_t>(chunk.bytes).subspan(pos, n), 0);
        pos += n;
      }
    }
    ASSERT_GE(sink.samples.size(), live.samples.size()) << "trial " << trial;
    std::size_t differ = 0, first = 0;
    for (std::size_t i = 0; i < live.samples.size(); ++i) {
      const bool same = sink.samples[i].acc == live.samples[i].acc && sink.samples[i].t == live.samples[i].t &&
                        sink.samples[i].lost_before == live.samples[i].lost_before;
      if (!same && differ++ == 0) first = i;
    }
    EXPECT_EQ(differ, 0u) << "trial " << trial << ": first difference at sample " << first;
  }
}

}  // namespace
}  // namespace gaitd::drivers::shimmer3
