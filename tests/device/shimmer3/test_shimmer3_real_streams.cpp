// What real Shimmer3 units and their SD cards give that the emulator does not (issue 13): the last
// packet of a recording, a raw stream without its inquiry, a record stamped 0, packets out of
// order, a byte stream that lost bytes near the Bluetooth bandwidth limit, and SD-card data files
// of both IMU generations with their header calibration. Every byte is written from
// docs/reference/shimmer3.md by shimmer3_doc_bytes.hpp, not by the emulator or the codec.
#include <Eigen/Dense>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <gtest/gtest.h>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <thread>
#include <unistd.h>

#include "core/clock.hpp"
#include "daemon/offline/analyzer.hpp"
#include "drivers/shimmer3/hints.hpp"
#include "drivers/shimmer3/driver.hpp"
#include "drivers/shimmer3/sdlog.hpp"
#include "drivers/shimmer3/session.hpp"
#include "drivers/transport/memory_transport.hpp"
#include "shimmer3_doc_bytes.hpp"
#include "tests/device/raw_decode.hpp"

namespace gaitd::drivers::shimmer3 {
namespace {

namespace doc = gaitd::test::shimmer3_doc;
using doc::Bytes;

class Sink : public SessionSink {
 public:
  void on_stream(std::size_t i, const core::StreamInfo& info) override {
    if (streams.size() <= i) streams.resize(i + 1);
    streams[i] = info;
  }
  void on_sample(const core::RawSample& s) override { samples.push_back(s); }
  void on_device_message(std::string_view text) override { messages.emplace_back(text); }
  std::vector<core::RawSample> of(const std::string& suffix) const {
    std::vector<core::RawSample> out;
    for (const core::RawSample& s : samples)
      if (s.stream < streams.size() && streams[s.stream].name.ends_with(suffix)) out.push_back(s);
    return out;
  }
  std::vector<core::StreamInfo> streams;
  std::vector<core::RawSample> samples;
  std::vector<std::string> messages;
};

constexpr std::array<std::uint8_t, 4> kConfig = {0x98, 0x09, 0x39, 0x08};  // WR ±8 g (DLHC code 2), mag gain 1

doc::Sample sample_of(std::uint32_t k) {
  doc::Sample s;
  // Near-zero WR axes and an LN reading of 0x07FF: payload bytes that are 00 and FF (§6 "0x00 /
  // 0xFF ambiguity") in every packet.
  s.ln = {static_cast<std::uint16_t>(2047 + (k % 7)), 2047, static_cast<std::uint16_t>(1200 + (k % 300))};
  s.vbatt = 2852;
  s.gyro = {static_cast<std::int16_t>(k % 50), -3, 0};
  s.wr = {0, static_cast<std::int16_t>(-16 * static_cast<int>(k % 3)), static_cast<std::int16_t>(16 * (k % 200))};
  s.mag = {120, static_cast<std::int16_t>(-40 - static_cast<int>(k % 10)), 300};
  return s;
}

TEST(Shimmer3RealStreams, DocCrcMatchesTheReferenceVectors) {
  // §1.2: the C# unit-test vector and the CS simulator's inquiry in 1-byte mode.
  const Bytes packet = {0x00, 0xb6, 0xf8, 0xbb, 0xff, 0x80, 0x00, 0x01, 0x80,
                        0x00, 0x01, 0xff, 0x80, 0x00, 0x01, 0x80, 0x00, 0x01};
  EXPECT_EQ(doc::crc16(packet), 0x938a);
  EXPECT_EQ(doc::crc16({0xff, 0x02, 0x80, 0x02, 0x02, 0xff, 0x01, 0x08, 0x00, 0x01}) & 0xFF, 0x86);
}

// A raw stream as `cat /dev/rfcomm0` records it: the inquiry response at its head (DESIGN.md §4),
// then 512 Hz packets with 3-byte timestamps that wrap during the recording.
Bytes raw_stream(std::uint32_t n, std::uint32_t first_ts, bool ahtr = false) {
  Bytes out = doc::inquiry(64, kConfig, doc::gait_channels(ahtr));
  for (std::uint32_t k = 0; k < n; ++k) {
    const Bytes p = doc::packet((first_ts + 64 * k) & 0xFFFFFF, 3, sample_of(k), ahtr);
    out.insert(out.end(), p.begin(), p.end());
  }
  return out;
}

TEST(Shimmer3RealStreams, TheLastPacketIsPublishedAtTheEndOfInput) {
  const Bytes stream = raw_stream(300, 0xFFFFFF - 64 * 100);
  Sink sink;
  Shimmer3Session session(sink, {});
  session.on_bytes_in(stream, 1);
  EXPECT_EQ(session.stats().samples, 2u * 299u);  // the last one waits for the next byte (§6)
  session.finish(2);
  ASSERT_EQ(session.stats().samples, 2u * 300u);
  const auto ln = sink.of("/accel_ln");
  ASSERT_EQ(ln.size(), 300u);
  EXPECT_NEAR(ln.back().t, 299 * 64 / 32768.0, 1e-12);
  EXPECT_EQ(ln.back().acc.z(), sample_of(299).ln[2]);
  EXPECT_EQ(session.stats().lost_samples, 0u);
  EXPECT_EQ(session.stats().rejected_bytes, 0u);
}

TEST(Shimmer3RealStreams, TheLastPacketIsCheckedBeforeItIsPublished) {
  // Off the sample grid and without CRC: nothing vouches for it, so it is counted, not published.
  Bytes stream = raw_stream(50, 1000);
  const Bytes odd = doc::packet(1000 + 64 * 50 + 23, 3, sample_of(50), false);
  stream.insert(stream.end(), odd.begin(), odd.end());
  Sink sink;
  Shimmer3Session session(sink, {});
  session.on_bytes_in(stream, 1);
  session.finish(2);
  EXPECT_EQ(sink.of("/accel_ln").size(), 50u);
  EXPECT_EQ(session.stats().rejected_bytes, odd.size());
}

TEST(Shimmer3RealStreams, TheLastPacketWithCrcIsPublished) {
  // LogAndStream ≥ 0.13.7 with 2-byte CRC (§1.2): the host's SET_CRC and the device's ack carry the
  // mode; the inquiry is given as --inquiry would give it.
  SessionOptions options;
  options.hints["inquiry"] = shimmer3::hex_text(doc::inquiry(64, kConfig, doc::gait_channels(false)));
  Sink sink;
  Shimmer3Session session(sink, options);
  session.on_bytes_out(Bytes{0x8B, 0x02});
  Bytes ack = {0xFF};
  doc::append_crc(ack, 2);  // the ack of SET_CRC already carries the new CRC
  session.on_bytes_in(ack, 0);
  session.on_bytes_out(Bytes{0x07});
  ack = {0xFF};
  doc::append_crc(ack, 2);
  Bytes stream = ack;
  for (std::uint32_t k = 0; k < 40; ++k) {
    const Bytes p = doc::packet(5000 + 64 * k, 3, sample_of(k), false, 2);
    stream.insert(stream.end(), p.begin(), p.end());
  }
  session.on_bytes_in(stream, 1);
  EXPECT_EQ(sink.of("/accel_wr").size(), 39u);
  session.finish(2);
  EXPECT_EQ(sink.of("/accel_wr").size(), 40u);
  EXPECT_EQ(session.stats().bad_checksum, 0u);
}

TEST(Shimmer3RealStreams, ADisconnectPublishesTheLastPacket) {
  // Live: the device vanishes (Bluetooth out of range) right after a packet. The driver's stream()
  // ends with the link's error, and the packet no byte followed is in the stream (issue 13 item 2).
  auto [device, host] = MemoryTransport::pair();
  const Bytes stream = raw_stream(25, 777);
  ASSERT_TRUE(device->write(stream));
  device->close();
  Sink sink;
  DeviceConfig config;
  config.driver = "shimmer3";
  config.port = "/dev/rfcomm-test";
  core::SteadyClock clock;
  Shimmer3Driver driver(config, sink, clock);
  std::atomic<bool> stop{false};
  auto streamed = driver.stream(*host, stop);
  ASSERT_FALSE(streamed);
  EXPECT_EQ(streamed.error().code, Errc::kClosed);
  EXPECT_EQ(sink.of("/accel_ln").size(), 25u);
}

using test::write_temp;

// `gaitctl decode` on the bytes, its output split into JSON objects.
struct Decoded {
  Expected<offline::DecodeSummary> result = make_error(Errc::kIo, "not run");
  std::vector<nlohmann::json> lines;
};
Decoded decode_bytes(const Bytes& bytes, const std::string& driver, SessionOptions options = {}) {
  test::Decoded raw = test::decode_bytes(bytes, driver, std::move(options));
  Decoded d{std::move(raw.result), {}};
  std::istringstream in(raw.out);
  for (std::string line; std::getline(in, line);) d.lines.push_back(nlohmann::json::parse(line));
  return d;
}

TEST(Shimmer3RealStreams, ARawStreamWithoutItsInquirySaysWhatToPass) {
  // `gaitctl simulate --raw` without the handshake, or `cat /dev/rfcomm0` started after it: data
  // packets only. That is not "0 samples, fine" but an error naming --inquiry (issue 13 item 3).
  Bytes stream = raw_stream(500, 100);
  stream.erase(stream.begin(), stream.begin() + static_cast<std::ptrdiff_t>(
                                                    doc::inquiry(64, kConfig, doc::gait_channels(false)).size()));
  const Decoded d = decode_bytes(stream, "shimmer3");
  ASSERT_FALSE(d.result);
  EXPECT_EQ(d.result.error().code, Errc::kInvalidArgument);
  EXPECT_NE(d.result.error().message.find("--inquiry"), std::string::npos) << d.result.error().message;
  ASSERT_FALSE(d.lines.empty());
  EXPECT_EQ(d.lines.back()["class"], "SUMMARY");  // what was seen is still reported

  // The same through `gaitctl analyze`: an error, not a header and nothing.
  const std::string path = write_temp(stream);
  auto feed = offline::RawFileFeed::open(path, "shimmer3", {});
  ASSERT_TRUE(feed);
  std::ostringstream rows;
  offline::Analyzer analyzer(offline::AnalyzeOptions{}, rows);
  auto analyzed = analyzer.run(**feed);
  std::filesystem::remove(path);
  ASSERT_FALSE(analyzed);
  EXPECT_NE(analyzed.error().message.find("--inquiry"), std::string::npos);

  // With the inquiry given, the same bytes decode (the flag the message names is the fix).
  SessionOptions options;
  options.hints["inquiry"] = shimmer3::hex_text(doc::inquiry(64, kConfig, doc::gait_channels(false)));
  const Decoded fixed = decode_bytes(stream, "shimmer3", options);
  ASSERT_TRUE(fixed.result) << fixed.result.error().message;
  EXPECT_EQ(fixed.result->samples, 1000u);
}

TEST(Shimmer3RealStreams, ARawStreamRecordedWithCrcDecodesWithoutFlags) {
  // `gaitctl simulate --raw`, or `cat /dev/rfcomm0` while gaitd's driver connects: the device's side
  // only. After the host's SET_CRC 2 (not in the file) every response and packet carries 2 CRC bytes
  // (§1.2); the decoder finds them at the stream's head instead of reading nothing.
  Bytes stream = {0xFF, 0x2F, 0x03, 0x00, 0x00, 0x00, 0x10, 0x09};  // FW: LogAndStream 0.16.9
  Bytes ack = {0xFF};
  doc::append_crc(ack, 2);  // SET_CRC's own ack already carries the CRC
  stream.insert(stream.end(), ack.begin(), ack.end());
  Bytes inquiry = doc::inquiry(64, kConfig, doc::gait_channels(false));
  doc::append_crc(inquiry, 2);
  stream.insert(stream.end(), inquiry.begin(), inquiry.end());
  stream.insert(stream.end(), ack.begin(), ack.end());  // START_STREAMING's ack
  for (std::uint32_t k = 0; k < 300; ++k) {
    const Bytes p = doc::packet(4000 + 64 * k, 3, sample_of(k), false, 2);
    stream.insert(stream.end(), p.begin(), p.end());
  }
  Sink sink;
  Shimmer3Session session(sink, {});
  session.on_bytes_in(stream, 1);
  session.finish(2);
  EXPECT_EQ(session.crc_bytes(), 2);
  EXPECT_EQ(sink.of("/accel_ln").size(), 300u);
  EXPECT_EQ(session.stats().lost_samples, 0u);
  EXPECT_EQ(session.stats().bad_checksum, 0u);
}

TEST(Shimmer3RealStreams, AWrongInquiryOrDriverIsNamed) {
  // An inquiry listing fewer channels than the packets carry: the sizes never fit.
  SessionOptions options;
  options.hints["inquiry"] = shimmer3::hex_text(doc::inquiry(64, kConfig, {0x00, 0x01, 0x02, 0x04, 0x05, 0x06}));
  Bytes stream = raw_stream(200, 100);
  stream.erase(stream.begin(), stream.begin() + static_cast<std::ptrdiff_t>(
                                                    doc::inquiry(64, kConfig, doc::gait_channels(false)).size()));
  const Decoded d = decode_bytes(stream, "shimmer3", options);
  ASSERT_FALSE(d.result);
  EXPECT_EQ(d.result.error().code, Errc::kInvalidArgument);
  EXPECT_NE(d.result.error().message.find("--inquiry or --timestamp-bytes"), std::string::npos)
      << d.result.error().message;

  // An SD-card file given to the Bluetooth decoder.
  doc::SdHeaderFields fields;
  Bytes file = doc::sd_header(fields);
  for (std::uint32_t k = 0; k < 40; ++k) {
    const Bytes r = doc::record(100 + 64 * k, 3, sample_of(k), false);
    file.insert(file.end(), r.begin(), r.end());
  }
  const Decoded sd = decode_bytes(file, "shimmer3");
  ASSERT_FALSE(sd.result);
  EXPECT_NE(sd.result.error().message.find("--driver shimmer3-sd"), std::string::npos) << sd.result.error().message;
}

constexpr std::uint32_t kStampedZero = 0xFFFFFFFF;  // a record stamped 0 instead of a slot

// The inquiry, then the packets of `slots` in that order (timestamps one period apart from `first`).
Bytes packets_of(std::uint32_t first, const std::vector<std::uint32_t>& slots) {
  Bytes stream = doc::inquiry(64, kConfig, doc::gait_channels(false));
  for (std::uint32_t k : slots) {
    const Bytes p = k == kStampedZero ? doc::packet(0, 3, sample_of(999), false)
                                      : doc::packet(first + 64 * k, 3, sample_of(k), false);
    stream.insert(stream.end(), p.begin(), p.end());
  }
  return stream;
}

// A raw stream decoded to its end.
struct Decode {
  explicit Decode(const Bytes& stream) {
    session.on_bytes_in(stream, 1);
    session.finish(2);
    ln = sink.of("/accel_ln");
  }
  Sink sink;
  Shimmer3Session session{sink, {}};
  std::vector<core::RawSample> ln;
};

std::vector<std::uint32_t> slots(std::uint32_t n) {
  std::vector<std::uint32_t> out;
  for (std::uint32_t k = 0; k < n; ++k) out.push_back(k);
  return out;
}

TEST(Shimmer3RealStreams, AZeroTimestampIsNotARollover) {
  // A record stamped 0 in the middle (LogAndStream 1.00.x–1.01.003 under SD back-pressure; shimmer3.md
  // §2): dropped and counted; the samples after it keep their times instead of moving 512 s late.
  std::vector<std::uint32_t> order = slots(200);
  order.insert(order.begin() + 101, kStampedZero);
  const Decode d(packets_of(7'406'116, order));
  ASSERT_EQ(d.ln.size(), 200u);
  for (std::uint32_t k = 0; k < 200; ++k) {
    ASSERT_NEAR(d.ln[k].t, 64.0 * k / 32768.0, 1e-12) << k;
    ASSERT_EQ(d.ln[k].lost_before, 0u) << k;
  }
  EXPECT_EQ(d.session.timestamp_stats().invalid_zero, 1u);
  EXPECT_EQ(d.session.stats().lost_samples, 0u);
}

TEST(Shimmer3RealStreams, PacketsOutOfOrderAreNotARollover) {
  // Packets 50 and 51 swapped, and packet 120 repeated: no wrap is counted (which would put every
  // later sample 512 s late), every published time increases, every slot is published or counted.
  std::vector<std::uint32_t> order = slots(200);
  std::swap(order[50], order[51]);
  order.insert(order.begin() + 121, 120);
  const Decode d(packets_of(90'000, order));
  const auto& ln = d.ln;
  ASSERT_GE(ln.size(), 198u);
  std::uint64_t slot_count = 0;
  for (std::size_t i = 0; i < ln.size(); ++i) {
    if (i > 0) {
      ASSERT_GT(ln[i].t, ln[i - 1].t);
    }
    const auto k = static_cast<std::uint32_t>(std::lround(ln[i].t * 32768.0 / 64.0));
    EXPECT_EQ(ln[i].acc.z(), sample_of(k).ln[2]) << "slot " << k;
    slot_count += 1 + ln[i].lost_before;
  }
  EXPECT_NEAR(ln.back().t, 199 * 64 / 32768.0, 1e-12);
  EXPECT_EQ(slot_count, 200u);
}

// Bytes lost near the Bluetooth bandwidth limit: 512 Hz of LN + VBATT + gyro + WR + mag (30-byte
// packets, ≈ 123 kbit/s on the RN42's SPP link) with bytes dropped inside packets here and there
// (the misaligned byte stream of Shimmer-C-API issue #17, shimmer3.md §6) and whole packets lost
// (BT_write drops, §6). Whatever is published must be exactly a sample that was sent, and every
// slot in between must be counted as lost.
void check_misaligned_stream(int crc_bytes) {
  constexpr std::uint32_t kPackets = 6000;
  const std::uint32_t first = 0xFFFFFF - 64 * 3000;  // wraps halfway
  Bytes stream;
  SessionOptions options;
  options.hints["inquiry"] = shimmer3::hex_text(doc::inquiry(64, kConfig, doc::gait_channels(false)));
  if (crc_bytes != 0) {
    Bytes ack = {0xFF};
    doc::append_crc(ack, crc_bytes);
    stream = ack;  // the ack of SET_CRC, sent below
  }
  std::uint32_t damaged = 0;
  for (std::uint32_t k = 0; k < kPackets; ++k) {
    Bytes p = doc::packet((first + 64 * k) & 0xFFFFFF, 3, sample_of(k), false, crc_bytes);
    if (k % 331 == 100) continue;  // lost whole
    if (k % 97 == 50) {
      const std::size_t at = 1 + k % 23;
      const std::size_t n = 1 + k % 5;
      p.erase(p.begin() + static_cast<std::ptrdiff_t>(at),
              p.begin() + static_cast<std::ptrdiff_t>(std::min(p.size(), at + n)));
      ++damaged;
    }
    stream.insert(stream.end(), p.begin(), p.end());
  }
  Sink sink;
  Shimmer3Session session(sink, options);
  if (crc_bytes != 0) session.on_bytes_out(Bytes{0x8B, static_cast<std::uint8_t>(crc_bytes)});
  for (std::size_t i = 0; i < stream.size(); i += 997)
    session.on_bytes_in(std::span<const std::uint8_t>(stream).subspan(i, std::min<std::size_t>(997, stream.size() - i)),
                        0);
  session.finish(0);

  EXPECT_GT(session.stats().resyncs, 0u);
  EXPECT_GT(session.stats().rejected_bytes, 0u);
  for (const char* suffix : {"/accel_ln", "/accel_wr"}) {
    const auto got = sink.of(suffix);
    SCOPED_TRACE(suffix);
    // Nearly everything intact is published: a damaged packet can take its neighbour along.
    EXPECT_GE(got.size(), kPackets - kPackets / 331 - 2 * damaged);
    std::uint64_t slots = 0;
    for (std::size_t i = 0; i < got.size(); ++i) {
      const auto k = static_cast<std::uint32_t>(std::lround(got[i].t * 32768.0 / 64.0));
      ASSERT_LT(k, kPackets);
      const doc::Sample truth = sample_of(k);
      const bool ln = std::string(suffix) == "/accel_ln";
      ASSERT_EQ(got[i].acc, ln ? core::Vec3(truth.ln[0], truth.ln[1], truth.ln[2])
                               : core::Vec3(truth.wr[0], truth.wr[1], truth.wr[2]))
          << "garbage published as slot " << k;
      ASSERT_EQ(got[i].gyro, core::Vec3(truth.gyro[0], truth.gyro[1], truth.gyro[2])) << "slot " << k;
      ASSERT_EQ(got[i].mag, core::Vec3(truth.mag[0], truth.mag[1], truth.mag[2])) << "slot " << k;
      ASSERT_NEAR(got[i].t * 32768.0, 64.0 * k, 1e-6) << "off the grid at slot " << k;
      slots += 1 + got[i].lost_before;
    }
    // The losses are the real gaps: published + counted = every slot up to the last one.
    const auto last = static_cast<std::uint64_t>(std::lround(got.back().t * 32768.0 / 64.0));
    EXPECT_EQ(slots, last + 1);
  }
}

TEST(Shimmer3RealStreams, AMisalignedStreamWithoutCrcResyncsAndPublishesNoGarbage) {
  check_misaligned_stream(0);
}

TEST(Shimmer3RealStreams, AMisalignedStreamWithCrcResyncsAndPublishesNoGarbage) {
  check_misaligned_stream(2);
}

// ---------------------------------------------------------------------------------------------
// SD-card data files (shimmer3.md §10)

// C = R⁻¹·K⁻¹·(u − b) with the block's values as the vendor applies them (shimmer3.md §5.1;
// log-and-stream-common docs/SHIMMER3_CALIBRATION.md §7), computed here from the test's own block.
Eigen::Vector3d vendor_calibrated(const doc::CalBlock& c, const Eigen::Vector3d& u, double sensitivity_scale = 1.0) {
  Eigen::Matrix3d r;
  for (int i = 0; i < 9; ++i) r(i / 3, i % 3) = c.alignment[static_cast<std::size_t>(i)] / 100.0;
  Eigen::Matrix3d k = Eigen::Matrix3d::Zero();
  for (int i = 0; i < 3; ++i) k(i, i) = c.sensitivity[static_cast<std::size_t>(i)] / sensitivity_scale;
  const Eigen::Vector3d b(c.offset[0], c.offset[1], c.offset[2]);
  return r.inverse() * k.inverse() * (u - b);
}

// The CS simulator's LN block (shimmer3.md §5.4) and non-default WR / gyro blocks.
const doc::CalBlock kLnCal{{2108, 2079, 2085}, {83, 83, 84}, {1, -100, 0, -100, 1, 0, -2, -1, -100}};
const doc::CalBlock kWrCal{{10, -20, 30}, {410, 405, 412}, {-100, 2, 0, 1, 100, -1, 0, 0, -100}};
const doc::CalBlock kGyroCal{{5, -3, 2}, {6550, 6560, 6540}, {0, -100, 0, -100, 0, 0, 0, 0, -100}};

// A file of n records at 512 Hz whose timestamps wrap (at record 150, exactly onto 0), with one
// record stamped 0 after record 400 and the two records after record 200 lost (a buffer refused while the card was
// busy, log-and-stream-common SDCard/shimmer_sd_write_buf.h putsRefusedFull).
Bytes sd_file(const doc::SdHeaderFields& fields, std::uint32_t n, bool ahtr, int ts_bytes = 3) {
  std::vector<Bytes> records;
  const std::uint32_t modulus = ts_bytes == 3 ? 0x1000000u : 0x10000u;
  const std::uint32_t first = modulus - 64 * 150;
  for (std::uint32_t k = 0; k < n; ++k) {
    if (k == 201 || k == 202) continue;
    records.push_back(doc::record((first + 64 * k) % modulus, ts_bytes, sample_of(k), ahtr));
    // Far from a wrap: a zero right after one (the last record within a second of it) is a wrap landing on zero.
    if (k == 400 && ts_bytes == 3) records.push_back(doc::record(0, ts_bytes, sample_of(999), ahtr));
  }
  Bytes file = doc::sd_header(fields);
  const Bytes blocks = doc::sd_blocks(records, (fields.trial_config0 & 0x04) != 0);
  file.insert(file.end(), blocks.begin(), blocks.end());
  return file;
}

const nlohmann::json* stream_summary(const Decoded& d) {
  for (const auto& j : d.lines)
    if (j["class"] == "SUMMARY") return &j;
  return nullptr;
}

void check_sd_decode(const Decoded& d, std::uint32_t n, bool ahtr, int ts_bytes) {
  ASSERT_TRUE(d.result) << d.result.error().message;
  std::map<std::string, std::vector<const nlohmann::json*>> by_stream;
  for (const auto& j : d.lines)
    if (j["class"] == "SAMPLE") by_stream[j["stream"]].push_back(&j);
  ASSERT_EQ(by_stream.size(), 2u);
  const auto& ln = by_stream["shimmer3-A1B2/accel_ln"];
  const auto& wr = by_stream["shimmer3-A1B2/accel_wr"];
  ASSERT_EQ(ln.size(), n - 2);
  ASSERT_EQ(wr.size(), n - 2);
  const double k_to_s = 64.0 / 32768.0;
  for (std::size_t i = 0; i < ln.size(); ++i) {
    const auto& j = *ln[i];
    const auto k = static_cast<std::uint32_t>(std::lround(j["t"].get<double>() / k_to_s));
    ASSERT_NEAR(j["t"].get<double>(), k * k_to_s, 1e-12);
    ASSERT_EQ(k, i < 201 ? i : i + 2) << "record " << i;
    EXPECT_EQ(j.value("lost_before", 0), k == 203 ? 2 : 0) << "record " << i;
    const doc::Sample s = sample_of(k);
    // LN: the file's block on the first generation; erased (all 00) on the second: KXTC9-2050
    // defaults 2253 / 92 and the Kionix alignment (§5.3).
    const doc::CalBlock ln_cal =
        ahtr ? doc::CalBlock{{2253, 2253, 2253}, {92, 92, 92}, {0, -100, 0, -100, 0, 0, 0, 0, -100}} : kLnCal;
    const Eigen::Vector3d expect = vendor_calibrated(ln_cal, Eigen::Vector3d(s.ln[0], s.ln[1], s.ln[2]));
    for (int a = 0; a < 3; ++a) ASSERT_NEAR(j["acc"][a].get<double>(), expect[a], 1e-9) << "record " << i;
    // Gyro in the file's block (sensitivity ×100, §5.2); the vendor's unit is deg/s, gaitd's rad/s.
    const Eigen::Vector3d gyro = vendor_calibrated(kGyroCal, Eigen::Vector3d(s.gyro[0], s.gyro[1], s.gyro[2]), 100.0) *
                                 (std::numbers::pi / 180.0);
    for (int a = 0; a < 3; ++a) ASSERT_NEAR(j["gyro"][a].get<double>(), gyro[a], 1e-12) << "record " << i;
    // Mag: the block is erased (all FF), so the defaults of §5.3 for the range: DLHC gain 1
    // (1100, 1100, 980), AHTR 667, each with its alignment.
    const doc::CalBlock mag_cal =
        ahtr ? doc::CalBlock{{0, 0, 0}, {667, 667, 667}, {0, -100, 0, 100, 0, 0, 0, 0, -100}}
             : doc::CalBlock{{0, 0, 0}, {1100, 1100, 980}, {-100, 0, 0, 0, 100, 0, 0, 0, -100}};
    const Eigen::Vector3d mag = vendor_calibrated(mag_cal, Eigen::Vector3d(s.mag[0], s.mag[1], s.mag[2]));
    for (int a = 0; a < 3; ++a) ASSERT_NEAR(j["mag"][a].get<double>(), mag[a], 1e-12) << "record " << i;
  }
  for (std::size_t i = 0; i < wr.size(); ++i) {
    const auto& j = *wr[i];
    const auto k = static_cast<std::uint32_t>(std::lround(j["t"].get<double>() / k_to_s));
    const doc::Sample s = sample_of(k);
    // WR: the file's block on the first generation; on the second the header's block is erased and
    // the LSM303AHTR default for config code 2 (±4 g on the AH, §1.3) applies: 836, AH alignment.
    const doc::CalBlock wr_cal =
        ahtr ? doc::CalBlock{{0, 0, 0}, {836, 836, 836}, {0, -100, 0, 100, 0, 0, 0, 0, -100}} : kWrCal;
    const Eigen::Vector3d expect = vendor_calibrated(wr_cal, Eigen::Vector3d(s.wr[0], s.wr[1], s.wr[2]));
    for (int a = 0; a < 3; ++a) ASSERT_NEAR(j["acc"][a].get<double>(), expect[a], 1e-9) << "record " << i;
  }
  const nlohmann::json* summary = stream_summary(d);
  ASSERT_NE(summary, nullptr);
  EXPECT_EQ((*summary)["lost_samples"], 4);  // two per stream
  EXPECT_EQ((*summary)["rejected_bytes"], 0);
  EXPECT_EQ((*summary)["bad_length"], ts_bytes == 3 ? 1 : 0);  // the record stamped 0
  EXPECT_EQ((*summary)["device"], "shimmer3-A1B2");
}

TEST(Shimmer3SdFiles, FirstGenerationWithoutSyncDecodesWithTheHeaderCalibration) {
  doc::SdHeaderFields fields;
  fields.wr = doc::cal_bytes(kWrCal);
  fields.gyro = doc::cal_bytes(kGyroCal);
  fields.ln = doc::cal_bytes(kLnCal);
  fields.mag.fill(0xFF);  // erased: defaults
  const Bytes file = sd_file(fields, 700, false);
  check_sd_decode(decode_bytes(file, "shimmer3-sd"), 700, false, 3);
}

TEST(Shimmer3SdFiles, SecondGenerationSyncedFileDecodesItsBlocks) {
  // SR31-6 (LSM303AHTR + KXTC9-2050, §4), a synchronised trial: every 512-byte buffer begins with a
  // 9-byte sync offset (§10.4), so records do not run on across buffers.
  doc::SdHeaderFields fields;
  fields.card = {31, 6, 0};
  fields.trial_config0 = 0x04;
  fields.gyro = doc::cal_bytes(kGyroCal);
  fields.wr.fill(0xFF);
  fields.mag.fill(0xFF);
  fields.ln.fill(0x00);  // never written: defaults as well (§5.2)
  const Bytes file = sd_file(fields, 700, true);
  check_sd_decode(decode_bytes(file, "shimmer3-sd"), 700, true, 3);

  Sink sink;
  Shimmer3SdSession session(sink, {});
  session.on_bytes_in(file, 0);
  session.finish(0);
  EXPECT_EQ(session.record_size(), 29u);
  EXPECT_EQ(session.records_per_block(), 17u);  // (512 − 9) / 29
  EXPECT_EQ(session.sync_heads(), (699u + 16u) / 17u);
  ASSERT_TRUE(session.header());
  EXPECT_EQ(session.header()->initial_timestamp, 0x12'3456'7890u);
}

TEST(Shimmer3SdFiles, OldSdLogFilesHaveTwoByteTimestamps) {
  // SDLog before 0.11.5 stamps 2 bytes (§2): the counter wraps every 2 s.
  doc::SdHeaderFields fields;
  fields.fw_id = 2;
  fields.fw_minor = 11;
  fields.fw_internal = 4;
  fields.wr = doc::cal_bytes(kWrCal);
  fields.gyro = doc::cal_bytes(kGyroCal);
  fields.ln = doc::cal_bytes(kLnCal);
  fields.mag.fill(0xFF);
  const Bytes file = sd_file(fields, 2000, false, 2);
  check_sd_decode(decode_bytes(file, "shimmer3-sd"), 2000, false, 2);
}

TEST(Shimmer3SdFiles, TheLastRecordAndACutOneAtTheEnd) {
  doc::SdHeaderFields fields;
  Bytes file = sd_file(fields, 100, false);
  Sink sink;
  Shimmer3SdSession session(sink, {});
  session.on_bytes_in(file, 0);
  EXPECT_EQ(sink.of("/accel_ln").size(), 100u);  // every record, the last one included: no lookahead
  const Bytes cut = doc::record(0xFFFFFF - 64 * 150 + 64 * 100, 3, sample_of(100), false);
  session.on_bytes_in(std::span<const std::uint8_t>(cut).first(10), 0);
  session.finish(0);
  EXPECT_EQ(sink.of("/accel_ln").size(), 100u);
  EXPECT_EQ(session.stats().rejected_bytes, 10u);
}

TEST(Shimmer3SdFiles, AnalyzeRunsThePipelineOnAnSdFile) {
  doc::SdHeaderFields fields;
  fields.ln = doc::cal_bytes(kLnCal);
  const std::string path = write_temp(sd_file(fields, 3000, false));
  auto feed = offline::RawFileFeed::open(path, "shimmer3-sd", {});
  ASSERT_TRUE(feed);
  std::ostringstream rows;
  offline::Analyzer analyzer(offline::AnalyzeOptions{}, rows);
  auto analyzed = analyzer.run(**feed);
  std::filesystem::remove(path);
  ASSERT_TRUE(analyzed) << analyzed.error().message;
  EXPECT_EQ(analyzed->samples, 2u * 2998u);
  EXPECT_EQ(analyzed->streams, (std::vector<std::string>{"shimmer3-A1B2/accel_ln", "shimmer3-A1B2/accel_wr"}));
}

TEST(Shimmer3SdFiles, WhatIsNotAShimmer3SdFileIsRefusedAndSaysWhy) {
  doc::SdHeaderFields fields;
  Bytes shimmer3r = doc::sd_header(fields);
  shimmer3r[31] = 10;  // Shimmer3R: a 384-byte header and other sensors
  Decoded d = decode_bytes(shimmer3r, "shimmer3-sd");
  ASSERT_FALSE(d.result);
  EXPECT_EQ(d.result.error().code, Errc::kUnsupported);
  EXPECT_NE(d.result.error().message.find("Shimmer3R"), std::string::npos);

  d = decode_bytes(raw_stream(100, 5), "shimmer3-sd");  // Bluetooth bytes
  ASSERT_FALSE(d.result);
  EXPECT_EQ(d.result.error().code, Errc::kCorrupt);
  EXPECT_NE(d.result.error().message.find("offset 30"), std::string::npos) << d.result.error().message;

  d = decode_bytes(Bytes(100, 0xFF), "shimmer3-sd");
  ASSERT_FALSE(d.result);
  EXPECT_NE(d.result.error().message.find("shorter than the 256-byte"), std::string::npos);

  fields.sensors = {0x04, 0x00, 0x00};  // GSR only: no accelerometer
  d = decode_bytes(doc::sd_header(fields), "shimmer3-sd");
  ASSERT_FALSE(d.result);
  EXPECT_NE(d.result.error().message.find("neither accelerometer"), std::string::npos) << d.result.error().message;
}

TEST(Shimmer3SdFiles, AnyBytesAfterAValidHeaderAreAccountedFor) {
  // A file is untrusted input: whatever follows the header is decoded, counted as rejected, or a
  // sync head; nothing crashes and every byte is accounted for.
  std::uint32_t state = 12345;
  const auto next = [&state] {
    state = state * 1664525u + 1013904223u;
    return static_cast<std::uint8_t>(state >> 24);
  };
  for (int round = 0; round < 40; ++round) {
    doc::SdHeaderFields fields;
    fields.trial_config0 = round % 2 == 0 ? 0x04 : 0x00;
    fields.sensors = {next(), next(), next()};
    fields.config = {next(), next(), next(), next()};
    fields.ticks = static_cast<std::uint16_t>(1 + next());
    Bytes file = doc::sd_header(fields);
    const std::size_t tail = 1 + static_cast<std::size_t>(next()) * 40;
    for (std::size_t i = 0; i < tail; ++i) file.push_back(next());
    Sink sink;
    Shimmer3SdSession session(sink, {});
    for (std::size_t i = 0; i < file.size(); i += 333)
      session.on_bytes_in(std::span<const std::uint8_t>(file).subspan(i, std::min<std::size_t>(333, file.size() - i)),
                          0);
    session.finish(0);
    const DecodeStats& st = session.stats();
    EXPECT_EQ(st.bytes, file.size());
    if (session.record_size() != 0) {
      EXPECT_EQ(kSdHeaderSize + st.frames * session.record_size() + session.sync_heads() * kSdSyncHeadSize +
                    st.rejected_bytes,
                file.size())
          << "round " << round;
    } else {
      EXPECT_EQ(st.samples, 0u);  // a bitmap with an unknown channel or no record: nothing decoded
    }
  }
}

TEST(Shimmer3SdFiles, ChannelOrderFollowsTheFirmware) {
  // log-and-stream-common docs/SHIMMER3_STREAMING_DATA_FORMAT.md §4.1: ADC block (LN, VBATT, ext
  // A7, A6, A15, int A12, strain, A13, A14, GSR or A1), gyro, WR, mag (X, Z, Y on the DLHC), MPU
  // accel and mag, BMP, ExG.
  EXPECT_EQ(sd_channels(0x00'30'E0, ImuGeneration::kLsm303dlhc), Bytes(doc::gait_channels(false)));
  EXPECT_EQ(sd_channels(0x00'30'E0, ImuGeneration::kLsm303ahtr), Bytes(doc::gait_channels(true)));
  EXPECT_EQ(sd_channels(0x04'04'07, ImuGeneration::kLsm303dlhc),
            (Bytes{0x0D, 0x0E, 0x1C, 0x1A, 0x1B}));  // ext A7, A6, GSR (A1 yields), BMP
  EXPECT_EQ(sd_channels(0x80'8B'00 | 0x18, ImuGeneration::kLsm303dlhc),
            (Bytes{0x0F, 0x11, 0x27, 0x28, 0x12, 0x13, 0x1D, 0x1E, 0x1F, 0x20, 0x21, 0x22}));
}

}  // namespace
}  // namespace gaitd::drivers::shimmer3
