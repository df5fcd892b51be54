// Golden decodes of the Shimmer3 captures in tests/data/shimmer3/ (regression snapshots: README.md
// there): each capture <name>.bin is the raw byte stream a device sent (no host bytes, as `gaitctl
// decode` reads it), <name>.txt says what it is, <name>.golden.csv is its decoded output, printed by
// the drivers' one golden harness (tests/unit/drivers/golden_harness.hpp): Shimmer3Session decodes
// every capture whole and in 7-byte reads and must give the golden text exactly.
//
// Regenerate the captures (from the emulator, driven by the real driver) and the goldens with
//   GAITD_REGENERATE_SHIMMER3_GOLDEN=1 build/release/tests/unit/drivers/shimmer3/test_shimmer3_golden
// or only the goldens, from the captures as they are, with GAITD_REGENERATE_SHIMMER3_GOLDEN=decodes,
// and say in the commit why the output changed.
#include <gtest/gtest.h>

#include <sstream>

#include "../golden_harness.hpp"
#include "drivers/shimmer3/driver.hpp"
#include "drivers/shimmer3/emulator.hpp"
#include "drivers/transport/emulated_transport.hpp"
#include "test_support.hpp"
#include "virtual_link.hpp"

namespace gaitd::drivers::shimmer3 {
namespace {

using testing::RecordingSink;
using testing::TapTransport;
namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;
using golden::read_file;
using golden::write_file;

fs::path data_dir() {
  return golden::data_dir("shimmer3");
}

struct Capture {
  const char* name;
  const char* model;
  const char* scenario;
  bool gyro;
  double range_g;
  bool faults;
  bool driver;  // true: the real driver's handshake; false: a stream that starts with the inquiry
  const char* setup;
};

const Capture kCaptures[] = {
    {"bts_512hz_dlhc", "shimmer3-bts", "paper:exp1", false, 8, false, true,
     "BtStream 0.7.0, LSM303DLHC: the driver's connect sequence (dummy read lost, version, firmware, "
     "daughter card, sensors, 512 Hz, +-8 g, rates, calibration, inquiry, start), 2 s of LN+WR+mag, "
     "STOP ack on the last packet"},
    {"bts_512hz_ahtr_gyro", "shimmer3-bts+imu=lsm303ahtr", "paper:exp3", true, 16, false, true,
     "BtStream 0.7.0, LSM303AHTR (SR31-6): as bts_512hz_dlhc with the gyro and +-16 g (AH range code 1); "
     "mag little-endian X,Y,Z"},
    {"ls_stream_with_inquiry", "shimmer3-ls+first=kept", "paper:exp2", false, 8, false, false,
     "LogAndStream 0.16.9 without CRC: the capture starts with the inquiry response, then the START ack "
     "and 2 s of LN+WR+mag with 3-byte timestamps and an unsolicited status (dock) every 0.5 s"},
    {"bts_noisy_line", "shimmer3-bts", "paper:exp1", false, 8, true, true,
     "as bts_512hz_dlhc on a line with 1e-3 bit flips, 2 % dropped and 2 % truncated packets "
     "(emulator faults, seed 3): resynchronisation, loss counting, and what slips through without CRC"},
};

golden::MakeSession session_for(const Capture& c) {
  return [&c](SessionSink& sink) {
    SessionOptions options;
    options.source = c.name;
    return std::make_unique<Shimmer3Session>(sink, options);
  };
}

// --- regeneration ---

Bytes generate(const Capture& c) {
  EmulatorConfig config;
  config.model = std::string(c.model) + (c.driver ? "" : "+dock=0.5");
  config.scenario = c.scenario;
  config.seed = 1;
  if (c.faults) {
    config.faults.bit_flip_rate = 1e-3;
    config.faults.drop_probability = 0.02;
    config.faults.truncate_probability = 0.02;
    config.faults.seed = 3;
  }
  auto created = Shimmer3Emulator::create(config);
  EXPECT_TRUE(created);
  if (!created) return {};
  core::ManualClock clock(0);
  EmulatedTransport link(std::move(*created), clock, "/dev/rfcomm0");
  TapTransport tap(link);
  if (c.driver) {
    RecordingSink sink;
    DeviceConfig dc;
    dc.driver = "shimmer3";
    dc.rate_hz = 512;
    dc.family["wr_range_g"] = c.range_g;
    if (c.gyro) dc.sensors = {"accel_ln", "accel_wr", "mag", "gyro"};
    Shimmer3Driver driver(dc, sink, clock);
    EXPECT_TRUE(driver.start(tap));
    std::atomic<bool> stop{false};
    sink.stop = &stop;
    sink.stop_after = 2 * 1024;
    EXPECT_TRUE(driver.stream(tap, stop));
    sink.stop = nullptr;
    driver.halt(tap);
    return tap.device_bytes();
  }
  // By hand, without SET_CRC: sensors LN + mag (S0 0xA0) + WR (S1 0x10), 512 Hz, ±8 g, 1.344 kHz.
  const auto send = [&](Bytes b) { EXPECT_TRUE(link.write(b)); };
  const auto drain = [&](std::int64_t ns, Bytes* keep) {
    std::array<std::uint8_t, 4096> buffer{};
    const std::int64_t until = clock.now_ns() + ns;
    while (clock.now_ns() < until) {
      Expected<std::size_t> n = link.read(buffer, until - clock.now_ns());
      if (!n) break;
      if (keep) keep->insert(keep->end(), buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(*n));
    }
  };
  for (Bytes command : {Bytes{0x08, 0xA0, 0x10, 0x00}, Bytes{0x05, 0x40, 0x00}, Bytes{0x09, 0x02}, Bytes{0x40, 0x09}}) {
    send(command);
    drain(20'000'000, nullptr);
  }
  Bytes out;
  send({op::kInquiry});
  drain(20'000'000, &out);
  send({op::kStartStreaming});
  drain(2'100'000'000, &out);
  return out;
}

void regenerate_decodes() {
  for (const Capture& c : kCaptures) golden::regenerate_decode(data_dir(), c.name, ".bin", session_for(c));
}

void regenerate() {
  fs::create_directories(data_dir());
  const std::string date = golden::today();
  for (const Capture& c : kCaptures) {
    const Bytes bytes = generate(c);
    write_file(data_dir() / (std::string(c.name) + ".bin"), std::string(bytes.begin(), bytes.end()));
    std::ostringstream header;
    header << "capture: " << c.name << ".bin (raw bytes the device sent, no host bytes)\n"
           << "device: gaitd emulator, model " << c.model << ", seed 1, scenario " << c.scenario << "\n"
           << "setup: " << c.setup << "\n"
           << "decode: gaitctl decode --driver shimmer3 " << c.name << ".bin (no options needed)\n"
           << "generated: " << date << " by GAITD_REGENERATE_SHIMMER3_GOLDEN=1 test_shimmer3_golden\n";
    write_file(data_dir() / (std::string(c.name) + ".txt"), header.str());
    golden::regenerate_decode(data_dir(), c.name, ".bin", session_for(c));
  }
}

TEST(Shimmer3Golden, CapturesDecodeToTheirGoldenOutput) {
  if (const char* what = std::getenv("GAITD_REGENERATE_SHIMMER3_GOLDEN"))
    std::string(what) == "decodes" ? regenerate_decodes() : regenerate();
  for (const Capture& c : kCaptures) golden::expect_golden(data_dir(), c.name, ".bin", session_for(c), 1000);
}

// What the passive decode learned from the handshake responses alone.
TEST(Shimmer3Golden, RawHandshakeTeachesThePassiveSession) {
  const Bytes bytes = read_file(data_dir() / "bts_512hz_ahtr_gyro.bin");
  ASSERT_FALSE(bytes.empty());
  RecordingSink sink;
  Shimmer3Session session(sink, SessionOptions{});
  session.on_bytes_in(bytes, 0);
  ASSERT_TRUE(session.firmware());
  EXPECT_EQ(session.firmware()->id, kFwBtStream);
  EXPECT_EQ(session.timestamp_bytes(), 2);
  EXPECT_EQ(session.imu(), ImuGeneration::kLsm303ahtr);
  ASSERT_GE(sink.index_of("/accel_wr"), 0);
  const core::StreamInfo& wr = sink.streams[static_cast<std::size_t>(sink.index_of("/accel_wr"))];
  EXPECT_DOUBLE_EQ(wr.accel.range, 16 * core::kStandardGravity);
  EXPECT_TRUE(wr.has_gyro);
  EXPECT_EQ(session.stats().rejected_bytes, 0u);
  EXPECT_GE(sink.samples.size(), 2u * 1024u);
}

}  // namespace
}  // namespace gaitd::drivers::shimmer3
