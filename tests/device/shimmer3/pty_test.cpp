// Shimmer3Driver ↔ Shimmer3Emulator over a real pseudo-terminal, with the real clock: LN + WR + mag
// at 512 Hz for both timestamp widths and both LSM303 generations, values against the emulator's
// ground truth; 1e-3 bit flips with and without CRC; a device that vanishes and returns.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <gtest/gtest.h>
#include <thread>

#include "../../unit/drivers/shimmer3/test_support.hpp"
#include "drivers/emulator_host.hpp"
#include "drivers/shimmer3/driver.hpp"
#include "drivers/shimmer3/emulator.hpp"
#include "drivers/transport/pty_transport.hpp"

namespace gaitd::drivers::shimmer3 {
namespace {

using testing::RecordingSink;

struct Rig {
  Shimmer3Emulator* emulator = nullptr;  // owned by host
  std::unique_ptr<EmulatorHost> host;
};

Rig start_rig(const std::string& model, std::uint64_t seed, FaultConfig faults = {}) {
  EmulatorConfig config;
  config.model = model;
  config.scenario = "paper";
  config.seed = seed;
  config.faults = faults;
  Rig rig;
  Expected<std::unique_ptr<Shimmer3Emulator>> emulator = Shimmer3Emulator::create(config);
  EXPECT_TRUE(emulator);
  if (!emulator) return rig;
  (*emulator)->record_truth(1 << 20);
  rig.emulator = emulator->get();
  Expected<std::unique_ptr<EmulatorHost>> host =
      EmulatorHost::start_pty(std::move(*emulator), core::SteadyClock::instance(), {});
  if (!host) {
    rig.emulator = nullptr;
    return rig;
  }
  rig.host = std::move(*host);
  return rig;
}

DeviceConfig config_512hz() {
  DeviceConfig config;
  config.driver = "shimmer3";
  config.rate_hz = 512;
  config.family["wr_range_g"] = 8.0;
  return config;
}

// Streams until `samples` samples arrived (or a watchdog fires) and returns stream()'s result.
Expected<void> stream_for(Shimmer3Driver& driver, Transport& transport, RecordingSink& sink, std::size_t samples) {
  std::atomic<bool> stop{false};
  sink.stop = &stop;
  sink.stop_after = sink.samples.size() + samples;
  std::atomic<bool> done{false};
  std::thread watchdog([&] {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (!done.load() && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    stop.store(true);
  });
  Expected<void> result = driver.stream(transport, stop);
  done.store(true);
  watchdog.join();
  sink.stop = nullptr;
  return result;
}

// What a comparison of received samples with the emulator's truth found.
struct Comparison {
  std::size_t received = 0;
  std::size_t wrong = 0;          // counts or time differ from the packet sent at that time
  std::uint64_t lost = 0;         // Σ lost_before
  std::size_t span = 0;           // packets from the first to the last received one
  std::size_t not_delivered = 0;  // packets in the span that the link dropped, cut or corrupted
};

Comparison compare(const RecordingSink& sink, const Shimmer3Session& session, const Shimmer3Emulator& emulator) {
  Comparison c;
  const int ln_index = sink.index_of("/accel_ln");
  const int wr_index = sink.index_of("/accel_wr");
  const auto ln = sink.of(static_cast<std::size_t>(ln_index));
  const auto wr = sink.of(static_cast<std::size_t>(wr_index));
  EXPECT_EQ(ln.size(), wr.size());
  const std::vector<TruthRecord> truth = emulator.truth();
  const std::uint64_t modulus = session.timestamp_bytes() == 2 ? 1u << 16 : 1u << 24;
  // The first sample (t = 0) is the packet with the session's first timestamp.
  std::size_t anchor = truth.size();
  for (std::size_t i = 0; i < truth.size(); ++i)
    if (truth[i].timestamp % modulus == session.first_timestamp()) {
      anchor = i;
      break;
    }
  EXPECT_LT(anchor, truth.size());
  if (anchor == truth.size()) return c;
  const double period = session.sampling_ticks() / 32768.0;
  std::size_t last = anchor;
  for (std::size_t i = 0; i < ln.size() && i < wr.size(); ++i) {
    ++c.received;
    c.lost += ln[i].lost_before;
    const double steps = ln[i].t / period;
    const std::size_t k = anchor + static_cast<std::size_t>(std::llround(steps));
    last = std::max(last, k);
    const bool on_grid = std::abs(steps - std::round(steps)) < 1e-6;
    if (k >= truth.size() || !on_grid) {
      ++c.wrong;
      continue;
    }
    const TruthRecord& t = truth[k];
    const bool same = ln[i].acc == core::Vec3(t.ln[0], t.ln[1], t.ln[2]) &&
                      wr[i].acc == core::Vec3(t.wr[0], t.wr[1], t.wr[2]) &&
                      ln[i].mag == core::Vec3(t.mag[0], t.mag[1], t.mag[2]) && wr[i].t == ln[i].t;
    if (!same) ++c.wrong;
  }
  c.span = last - anchor + 1;
  for (std::size_t k = anchor; k <= last && k < truth.size(); ++k)
    if (!truth[k].link.intact()) ++c.not_delivered;
  return c;
}

struct Case {
  const char* model;
  int timestamp_bytes;
  ImuGeneration imu;
};

class Shimmer3Pty : public ::testing::TestWithParam<Case> {};

TEST_P(Shimmer3Pty, StreamsLnWrMagAt512HzEqualToTruth) {
  const Case c = GetParam();
  Rig rig = start_rig(c.model, 21);
  if (!rig.host) GTEST_SKIP() << "no pseudo-terminal available on this machine";
  Expected<std::unique_ptr<PtyTransport>> port = PtyTransport::open(rig.host->slave_path());
  ASSERT_TRUE(port) << port.error().message;
  RecordingSink sink;
  Shimmer3Driver driver(config_512hz(), sink, core::SteadyClock::instance());
  Expected<void> started = driver.start(**port);
  ASSERT_TRUE(started) << started.error().message;
  const Shimmer3Session& session = driver.shimmer_session();
  EXPECT_EQ(session.timestamp_bytes(), c.timestamp_bytes);
  EXPECT_EQ(session.imu(), c.imu);
  const auto t0 = std::chrono::steady_clock::now();
  Expected<void> streamed = stream_for(driver, **port, sink, 2 * 1024);
  const double host_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(streamed) << streamed.error().message;
  driver.halt(**port);
  rig.host->stop();

  const Comparison cmp = compare(sink, session, *rig.emulator);
  EXPECT_GE(cmp.received, 1024u);
  EXPECT_EQ(cmp.wrong, 0u);
  EXPECT_EQ(cmp.lost, 0u);
  EXPECT_EQ(cmp.span, cmp.received);
  EXPECT_EQ(session.stats().rejected_bytes, 0u);
  // Device time advances exactly 1/512 s per sample; the host receives them at about that rate.
  const auto ln = sink.of(static_cast<std::size_t>(sink.index_of("/accel_ln")));
  ASSERT_GE(ln.size(), 1024u);
  EXPECT_NEAR(ln[1023].t - ln[0].t, 1023.0 / 512.0, 1e-9);
  const double device_s = ln.back().t - ln.front().t;
  EXPECT_GT(host_s, 0.5 * device_s);
  EXPECT_LT(host_s, 3.0 * device_s + 1.0);
  std::printf("%s: %zu samples per stream over %.2f s device time, %.2f s host time\n", c.model, ln.size(), device_s,
              host_s);
}

INSTANTIATE_TEST_SUITE_P(Firmware, Shimmer3Pty,
                         ::testing::Values(Case{"shimmer3-ls", 3, ImuGeneration::kLsm303dlhc},
                                           Case{"shimmer3-ls+imu=lsm303ahtr", 3, ImuGeneration::kLsm303ahtr},
                                           Case{"shimmer3-bts", 2, ImuGeneration::kLsm303dlhc},
                                           Case{"shimmer3-bts+imu=lsm303ahtr", 2, ImuGeneration::kLsm303ahtr}),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           std::string name = info.param.model;
                           for (char& ch : name)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return name;
                         });

Comparison run_with_bit_flips(const char* model, RecordingSink& sink, DecodeStats& stats) {
  FaultConfig faults;
  faults.bit_flip_rate = 1e-3;
  faults.seed = 17;
  Rig rig = start_rig(model, 33, faults);
  if (!rig.host) return {};
  Expected<std::unique_ptr<PtyTransport>> port = PtyTransport::open(rig.host->slave_path());
  EXPECT_TRUE(port);
  if (!port) return {};
  Shimmer3Driver driver(config_512hz(), sink, core::SteadyClock::instance());
  Expected<void> started = driver.start(**port);
  EXPECT_TRUE(started) << started.error().message;
  if (!started) return {};
  Expected<void> streamed = stream_for(driver, **port, sink, 2 * 2500);
  EXPECT_TRUE(streamed) << (streamed ? "" : streamed.error().message);
  driver.halt(**port);
  rig.host->stop();
  stats = driver.shimmer_session().stats();
  return compare(sink, driver.shimmer_session(), *rig.emulator);
}

TEST(Shimmer3PtyFaults, BitFlipsWithCrcGiveCountedLossesAndNoWrongSample) {
  RecordingSink sink;
  DecodeStats stats;
  const Comparison c = run_with_bit_flips("shimmer3-ls", sink, stats);
  if (c.received == 0 && stats.bytes == 0) GTEST_SKIP() << "no pseudo-terminal available on this machine";
  EXPECT_GE(c.received, 2000u);
  EXPECT_EQ(c.wrong, 0u);
  // Every packet of the span arrived or is counted lost; the ones the link damaged are among them.
  EXPECT_EQ(c.received + c.lost, c.span);
  EXPECT_GE(c.lost, c.not_delivered);
  EXPECT_GT(c.not_delivered, 0u);
  EXPECT_GT(stats.bad_checksum, 0u);
  EXPECT_GT(stats.resyncs, 0u);
  EXPECT_GT(stats.rejected_bytes, 0u);
  std::printf("CRC on: %zu received, %llu lost (%zu damaged on the link), %zu wrong, %llu bad CRC, %llu resyncs\n",
              c.received, static_cast<unsigned long long>(c.lost), c.not_delivered, c.wrong,
              static_cast<unsigned long long>(stats.bad_checksum), static_cast<unsigned long long>(stats.resyncs));
}

TEST(Shimmer3PtyFaults, BitFlipsWithoutCrcCountEveryLossAndReportWrongSamples) {
  RecordingSink sink;
  DecodeStats stats;
  const Comparison c = run_with_bit_flips("shimmer3-bts", sink, stats);
  if (c.received == 0 && stats.bytes == 0) GTEST_SKIP() << "no pseudo-terminal available on this machine";
  EXPECT_GE(c.received, 2000u);
  // Without a CRC a flipped payload bit cannot be seen: those samples slip through (reported), but
  // no packet disappears uncounted and time does not jump.
  EXPECT_EQ(c.received + c.lost, c.span);
  EXPECT_LT(c.wrong, c.received / 4);
  ::testing::Test::RecordProperty("wrong_samples_without_crc", static_cast<int>(c.wrong));
  std::printf("CRC off: %zu received, %llu lost (%zu damaged on the link), %zu wrong (%.1f %%), %llu resyncs\n",
              c.received, static_cast<unsigned long long>(c.lost), c.not_delivered, c.wrong,
              100.0 * static_cast<double>(c.wrong) / static_cast<double>(std::max<std::size_t>(c.received, 1)),
              static_cast<unsigned long long>(stats.resyncs));
}

TEST(Shimmer3PtyFaults, VanishingDeviceIsReconnectedOnItsNewPath) {
  FaultConfig faults;
  faults.disconnect_at_s = 3.0;
  faults.reconnect_after_s = 1.0;
  Rig rig = start_rig("shimmer3-ls+first=kept", 41, faults);
  if (!rig.host) GTEST_SKIP() << "no pseudo-terminal available on this machine";
  const std::string first_path = rig.host->slave_path();
  Expected<std::unique_ptr<PtyTransport>> port = PtyTransport::open(first_path);
  ASSERT_TRUE(port) << port.error().message;
  RecordingSink sink;
  Shimmer3Driver driver(config_512hz(), sink, core::SteadyClock::instance());
  ASSERT_TRUE(driver.start(**port));
  Expected<void> streamed = stream_for(driver, **port, sink, 1u << 30);
  ASSERT_FALSE(streamed);
  EXPECT_EQ(streamed.error().code, Errc::kClosed) << streamed.error().message;
  const std::size_t before = sink.samples.size();
  EXPECT_GT(before, 0u);
  port->reset();

  // The device returns on a new pty; the driver starts again there.
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (rig.host->connections() < 2 && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_GE(rig.host->connections(), 2u);
  const std::string second_path = rig.host->slave_path();
  port = PtyTransport::open(second_path);
  ASSERT_TRUE(port) << port.error().message;
  Expected<void> restarted = driver.start(**port);
  ASSERT_TRUE(restarted) << restarted.error().message;
  streamed = stream_for(driver, **port, sink, 2 * 512);
  ASSERT_TRUE(streamed) << streamed.error().message;
  driver.halt(**port);
  rig.host->stop();
  EXPECT_GE(sink.samples.size(), before + 2 * 512);
  EXPECT_EQ(sink.streams.size(), 2u);  // the same two streams, not new ones
  // The samples after the reconnect are the packets the emulator sent then.
  const std::vector<TruthRecord> truth = rig.emulator->truth();
  const auto ln = sink.of(static_cast<std::size_t>(sink.index_of("/accel_ln")));
  const core::RawSample& last = ln.back();
  bool found = false;
  for (const TruthRecord& t : truth)
    if (last.acc == core::Vec3(t.ln[0], t.ln[1], t.ln[2]) && last.mag == core::Vec3(t.mag[0], t.mag[1], t.mag[2]))
      found = true;
  EXPECT_TRUE(found);
  for (std::size_t i = 1; i < ln.size(); ++i) ASSERT_GT(ln[i].t, ln[i - 1].t);
  std::printf("reconnect: %s then %s, %zu samples before, %zu after\n", first_path.c_str(), second_path.c_str(), before,
              sink.samples.size() - before);
}

}  // namespace
}  // namespace gaitd::drivers::shimmer3
