// Shimmer3Session: what it learns from both directions, and the samples it makes from data packets.
#include "drivers/shimmer3/hints.hpp"
#include "drivers/shimmer3/session.hpp"

#include <gtest/gtest.h>
#include <random>

#include "test_support.hpp"

namespace gaitd::drivers::shimmer3 {
namespace {

using testing::concat;
using testing::hex;
using testing::make_inquiry;
using testing::make_packet;
using testing::PacketValues;
using testing::RecordingSink;

PacketValues values(std::uint32_t ts, int k = 0) {
  PacketValues v;
  v.ts = ts;
  v.ln[0] = 2000 + k, v.ln[1] = 2100 + k, v.ln[2] = 3000 - k;
  v.wr[0] = 16 * (10 + k), v.wr[1] = -16 * (20 + k), v.wr[2] = 16 * 408;
  v.mag[0] = 100 + k, v.mag[1] = -200 - k, v.mag[2] = 300 + k;
  v.gyro[0] = -5 - k, v.gyro[1] = 7 + k, v.gyro[2] = 1000;
  return v;
}

void feed(Shimmer3Session& s, const std::vector<std::uint8_t>& bytes, std::int64_t host_ns = 0) {
  s.on_bytes_in(bytes, host_ns);
}

TEST(Shimmer3Session, RawStreamWithInquiryOption3ByteDlhc) {
  RecordingSink sink;
  SessionOptions options;
  options.hints["inquiry"] = shimmer3::hex_text(make_inquiry(64, false, false, 2));  // ±8 g
  options.source = "/dev/rfcomm0";
  Shimmer3Session session(sink, options);
  ASSERT_EQ(sink.streams.size(), 2u);
  const int ln = sink.index_of("/accel_ln");
  const int wr = sink.index_of("/accel_wr");
  ASSERT_GE(ln, 0);
  ASSERT_GE(wr, 0);
  EXPECT_EQ(sink.streams[ln].accel.model, "KXRB5-2042");
  EXPECT_EQ(sink.streams[wr].accel.model, "LSM303DLHC");
  EXPECT_DOUBLE_EQ(sink.streams[wr].accel.range, 8 * core::kStandardGravity);
  EXPECT_EQ(sink.streams[wr].accel_cal.sensitivity.x(), 408);
  EXPECT_DOUBLE_EQ(sink.streams[ln].accel.rate_hz, 512.0);
  EXPECT_DOUBLE_EQ(sink.streams[wr].accel.resolution, 16.0 / 408.0);
  EXPECT_TRUE(sink.streams[ln].has_mag);
  EXPECT_FALSE(sink.streams[ln].has_gyro);
  EXPECT_EQ(sink.streams[ln].name, session.device().id + "/accel_ln");
  EXPECT_EQ(session.device().id, device_id_from_source("/dev/rfcomm0"));

  std::vector<std::uint8_t> bytes;
  for (int k = 0; k < 5; ++k) {
    const auto p = make_packet(values(0xFFFF00u + 64u * static_cast<unsigned>(k), k), 3, false, false);
    bytes.insert(bytes.end(), p.begin(), p.end());
  }
  feed(session, bytes, 42);
  session.finish(43);  // the end of input: the last packet is checked against the grid (§6)
  const auto ln_samples = sink.of(static_cast<std::size_t>(ln));
  const auto wr_samples = sink.of(static_cast<std::size_t>(wr));
  ASSERT_EQ(ln_samples.size(), 5u);
  ASSERT_EQ(wr_samples.size(), 5u);
  for (int k = 0; k < 5; ++k) {
    const PacketValues v = values(0, k);
    const auto& a = ln_samples[static_cast<std::size_t>(k)];
    const auto& b = wr_samples[static_cast<std::size_t>(k)];
    EXPECT_DOUBLE_EQ(a.t, k * 64 / 32768.0);  // crosses the 2^24 wrap at k = 4
    EXPECT_EQ(a.acc, core::Vec3(v.ln[0], v.ln[1], v.ln[2]));
    EXPECT_EQ(b.acc, core::Vec3(v.wr[0], v.wr[1], v.wr[2]));
    EXPECT_EQ(a.mag, core::Vec3(v.mag[0], v.mag[1], v.mag[2]));  // X,Z,Y big-endian on the wire
    EXPECT_EQ(b.mag, a.mag);
    EXPECT_EQ(a.flags & core::kAccInCounts, core::kAccInCounts);
    EXPECT_EQ(a.flags & core::kMagValid, core::kMagValid);
    EXPECT_EQ(a.flags & core::kGyroValid, 0u);
    EXPECT_EQ(a.host_ns, 42);
    EXPECT_EQ(a.lost_before, 0u);
  }
  EXPECT_EQ(session.stats().data_frames, 5u);
  EXPECT_EQ(session.stats().samples, 10u);
  EXPECT_EQ(session.stats().rejected_bytes, 0u);
}

TEST(Shimmer3Session, RawStream2ByteAhtrWithGyro) {
  RecordingSink sink;
  SessionOptions options;
  options.hints["inquiry"] = shimmer3::hex_text(make_inquiry(64, true, true, 1));  // AH code 1 = ±16 g
  options.hints["imu"] = "lsm303ahtr";
  options.hints["timestamp-bytes"] = "2";
  Shimmer3Session session(sink, options);
  const int ln = sink.index_of("/accel_ln");
  const int wr = sink.index_of("/accel_wr");
  EXPECT_EQ(sink.streams[ln].accel.model, "KXTC9-2050");
  EXPECT_EQ(sink.streams[wr].accel.model, "LSM303AHTR");
  EXPECT_DOUBLE_EQ(sink.streams[wr].accel.range, 16 * core::kStandardGravity);
  EXPECT_EQ(sink.streams[wr].accel_cal.sensitivity.x(), 209);
  EXPECT_EQ(sink.streams[ln].accel_cal.offset.x(), 2253);
  EXPECT_EQ(sink.streams[ln].mag_cal.sensitivity.x(), 667);
  EXPECT_TRUE(sink.streams[ln].has_gyro);
  std::vector<std::uint8_t> bytes;
  for (int k = 0; k < 4; ++k) {
    const auto p = make_packet(values(65536u - 128u + 64u * static_cast<unsigned>(k), k), 2, true, true);
    bytes.insert(bytes.end(), p.begin(), p.end());
  }
  bytes.push_back(0xFF);  // an ack after the last packet (of a command the file did not keep)
  feed(session, bytes);
  session.finish(0);
  const auto s = sink.of(static_cast<std::size_t>(ln));
  ASSERT_EQ(s.size(), 4u);
  for (int k = 0; k < 4; ++k) {
    const PacketValues v = values(0, k);
    EXPECT_DOUBLE_EQ(s[static_cast<std::size_t>(k)].t, k * 64 / 32768.0);
    EXPECT_EQ(s[static_cast<std::size_t>(k)].mag, core::Vec3(v.mag[0], v.mag[1], v.mag[2]));  // X,Y,Z LE
    EXPECT_EQ(s[static_cast<std::size_t>(k)].gyro, core::Vec3(v.gyro[0], v.gyro[1], v.gyro[2]));
    EXPECT_EQ(s[static_cast<std::size_t>(k)].flags & core::kGyroInCounts, core::kGyroInCounts);
  }
}

TEST(Shimmer3Session, MagByteOrderDependsOnTheImuGeneration) {
  // The same bytes decode differently: DLHC mag is big-endian X,Z,Y; AHTR little-endian X,Y,Z (§4, §9).
  // Two packets: without CRC the first is confirmed by the timestamp of the second.
  const auto packet =
      concat({hex("00 00 01 00"), hex("00 08 00 08 00 08"), hex("10 00 20 00 30 00"), hex("01 02 03 04 05 06"),
              hex("00 40 01 00"), hex("00 08 00 08 00 08"), hex("10 00 20 00 30 00"), hex("01 02 03 04 05 06")});
  const std::vector<std::uint8_t> ids_dlhc = hex("00 01 02 04 05 06 07 09 08");
  const std::vector<std::uint8_t> ids_ah = hex("00 01 02 04 05 06 07 08 09");
  for (const bool ah : {false, true}) {
    RecordingSink sink;
    SessionOptions options;
    options.hints["inquiry"] = shimmer3::hex_text(concat({hex("ff 02 40 00 90 9b 39 08 09 01"), ah ? ids_ah : ids_dlhc}));
    options.hints["imu"] = ah ? "lsm303ahtr" : "lsm303dlhc";
    Shimmer3Session session(sink, options);
    session.on_bytes_in(packet, 0);
    session.finish(0);
    ASSERT_EQ(sink.samples.size(), 4u);
    if (ah)
      EXPECT_EQ(sink.samples[0].mag, core::Vec3(0x0201, 0x0403, 0x0605));
    else
      EXPECT_EQ(sink.samples[0].mag, core::Vec3(0x0102, 0x0506, 0x0304));
  }
}

TEST(Shimmer3Session, StreamThatStartsWithTheInquiry) {
  for (const bool with_ack : {true, false}) {
    RecordingSink sink;
    Shimmer3Session session(sink, SessionOptions{});
    auto inquiry = make_inquiry(64, false, false, 2);
    if (!with_ack) inquiry.erase(inquiry.begin());
    std::vector<std::uint8_t> bytes = inquiry;
    for (int k = 0; k < 3; ++k) {
      const auto p = make_packet(values(1000u + 64u * static_cast<unsigned>(k), k), 3, false, false);
      bytes.insert(bytes.end(), p.begin(), p.end());
    }
    feed(session, bytes);
    session.finish(0);
    EXPECT_EQ(sink.streams.size(), 2u) << "with_ack=" << with_ack;
    EXPECT_EQ(sink.samples.size(), 6u) << "with_ack=" << with_ack;
    EXPECT_EQ(session.stats().rejected_bytes, 0u);
  }
}

// The handshake as the driver runs it, answered by hand-written device bytes.
struct Handshake {
  RecordingSink sink;
  Shimmer3Session session{sink, SessionOptions{}};
  void host(const std::vector<std::uint8_t>& bytes) { session.on_bytes_out(bytes); }
  void device(const std::vector<std::uint8_t>& bytes) { session.on_bytes_in(bytes, 0); }
};

TEST(Shimmer3Session, LearnsFromTheSimulatorHandshake) {
  Handshake h;
  h.host(hex("3f"));
  h.device(hex("ff 25 03"));
  EXPECT_EQ(h.session.command_status(1), CommandStatus::kAnswered);
  EXPECT_EQ(h.session.device().product, "Shimmer3");
  h.host(hex("2e"));
  h.device(hex("ff 2f 03 00 00 00 10 09"));
  ASSERT_TRUE(h.session.firmware());
  EXPECT_EQ(h.session.device().firmware, "LogAndStream 0.16.9");
  EXPECT_EQ(h.session.timestamp_bytes(), 3);
  h.host(hex("66 03 00"));
  h.device(hex("ff 65 03 30 04 02"));  // SR48-4-2: new IMU
  EXPECT_EQ(h.session.imu(), ImuGeneration::kLsm303ahtr);
  EXPECT_NE(h.session.device().hardware.find("SR48-4-2"), std::string::npos);
  // SET_CRC 1: the firmware switches mode before answering, so the ack already carries a CRC.
  h.host(hex("8b 01"));
  std::vector<std::uint8_t> ack = {0xFF};
  std::uint8_t c[2];
  write_crc(ack, 1, c);
  ack.push_back(c[0]);
  h.device(ack);
  EXPECT_EQ(h.session.command_status(4), CommandStatus::kAcked);
  EXPECT_EQ(h.session.crc_bytes(), 1);
  EXPECT_EQ(h.session.stats().rejected_bytes, 0u);
  // The simulator's status and vbatt responses with their CRC bytes.
  h.host(hex("72"));
  h.device(hex("ff 8a 71 21 f4"));
  EXPECT_EQ(h.session.command_status(5), CommandStatus::kAnswered);
  EXPECT_EQ(h.session.last_status_byte(), 0x21);
  h.host(hex("95"));
  h.device(hex("ff 8a 94 24 0b 80 61"));
  EXPECT_EQ(h.session.command_status(6), CommandStatus::kAnswered);
  h.host(hex("01"));
  h.device(hex("ff 02 80 02 02 ff 01 08 00 01 86"));
  EXPECT_EQ(h.session.command_status(7), CommandStatus::kAnswered);
  EXPECT_EQ(h.session.sampling_ticks(), 640);
  EXPECT_EQ(h.session.stats().bad_checksum, 0u);
  EXPECT_EQ(h.session.stats().rejected_bytes, 0u);
}

TEST(Shimmer3Session, LostFirstCommandIsSkipped) {
  Handshake h;
  h.host(hex("03"));  // the dummy read, lost by the RN42 (§6)
  h.host(hex("3f"));
  h.device(hex("ff 25 03"));
  EXPECT_EQ(h.session.command_status(1), CommandStatus::kUnanswered);
  EXPECT_EQ(h.session.command_status(2), CommandStatus::kAnswered);
  EXPECT_EQ(h.session.unanswered_commands(), 1u);
}

TEST(Shimmer3Session, SetCommandsTakeEffectOnTheirAck) {
  Handshake h;
  h.host(hex("2e"));
  h.device(hex("ff 2f 01 00 00 00 07 00"));  // BtStream 0.7.0: 2-byte timestamps
  EXPECT_EQ(h.session.timestamp_bytes(), 2);
  h.host(hex("05 40 00"));
  EXPECT_EQ(h.session.sampling_ticks(), 0);
  h.device(hex("ff"));  // a lone ack of the newest command resolves at once
  EXPECT_EQ(h.session.sampling_ticks(), 64);
  h.host(hex("09 03"));
  h.device(hex("ff"));
  EXPECT_EQ(h.session.wr_range_code(), 3);
  h.host(hex("3e"));  // unknown to BtStream: ignored, no answer
  h.host(hex("1c"));
  std::vector<std::uint8_t> cal = hex("ff 1b");
  const CalBlock block = default_cal_block(CalSensor::kWrAccel, ImuGeneration::kLsm303dlhc, 3);
  std::array<std::uint8_t, kCalBlockSize> raw{};
  write_cal_block(block, raw);
  raw[1] = 5;  // offset x = 5: a device calibration, not the default
  cal.insert(cal.end(), raw.begin(), raw.end());
  h.device(cal);
  EXPECT_EQ(h.session.command_status(5), CommandStatus::kAnswered);
  EXPECT_EQ(h.session.command_status(4), CommandStatus::kUnanswered);
  h.host(hex("01"));
  h.device(make_inquiry(64, false, false, 3));
  const int wr = h.sink.index_of("/accel_wr");
  ASSERT_GE(wr, 0);
  EXPECT_TRUE(h.sink.streams[wr].accel_cal.from_device);
  EXPECT_EQ(h.sink.streams[wr].accel_cal.offset.x(), 5);
  EXPECT_EQ(h.sink.streams[wr].accel_cal.sensitivity.x(), 135);  // ±16 g DLHC
  // A range change makes the device block stale: defaults of the new range until read again.
  h.host(hex("09 02"));
  h.device(hex("ff"));
  h.host(hex("01"));
  h.device(make_inquiry(64, false, false, 2));
  EXPECT_FALSE(h.sink.streams[wr].accel_cal.from_device);
  EXPECT_EQ(h.sink.streams[wr].accel_cal.sensitivity.x(), 408);
}

TEST(Shimmer3Session, AllFfCalibrationFallsBackToDefaults) {
  Handshake h;
  h.host(hex("2c"));
  std::vector<std::uint8_t> all = hex("ff 2d");
  all.insert(all.end(), 84, 0xFF);
  h.device(all);
  h.host(hex("01"));
  h.device(make_inquiry(64, false, true, 2));
  const int ln = h.sink.index_of("/accel_ln");
  EXPECT_FALSE(h.sink.streams[ln].accel_cal.from_device);
  EXPECT_EQ(h.sink.streams[ln].accel_cal.offset.x(), 2047);
  EXPECT_FALSE(h.sink.streams[ln].gyro_cal.from_device);
}

TEST(Shimmer3Session, DeviceIdFromTheInfomemMac) {
  Handshake h;
  h.host(hex("8e 06 e0 00"));  // GET_INFOMEM 6 bytes at 224 (NV_MAC_ADDRESS)
  h.device(hex("ff 8d 06 00 06 66 80 a1 b2"));
  EXPECT_TRUE(h.session.mac_known());
  EXPECT_EQ(h.session.device().id, "shimmer3-A1B2");
  h.session.set_source("/dev/rfcomm3");  // a MAC wins over the port
  EXPECT_EQ(h.session.device().id, "shimmer3-A1B2");
  EXPECT_EQ(device_id_from_source("/dev/serial/by-id/rfcomm-00:06:66:80:C3:D4"), "shimmer3-C3D4");
  EXPECT_EQ(device_id_from_source("/dev/rfcomm0"), device_id_from_source("/dev/rfcomm0"));
  EXPECT_NE(device_id_from_source("/dev/rfcomm0"), device_id_from_source("/dev/rfcomm1"));
}

TEST(Shimmer3Session, ZeroFfAmbiguityResynchronises) {
  RecordingSink sink;
  SessionOptions options;
  options.hints["inquiry"] = shimmer3::hex_text(make_inquiry(64, false, false, 2));
  Shimmer3Session session(sink, options);
  std::vector<std::uint8_t> bytes;
  auto append = [&](const std::vector<std::uint8_t>& b) { bytes.insert(bytes.end(), b.begin(), b.end()); };
  // Timestamps without 00 bytes so that the cut packet below holds no second frame start.
  constexpr std::uint32_t kBase = 0x0A0B0C;
  append(make_packet(values(kBase), 3, false, false));
  // A truncated packet (the link dropped its tail): its 00 header starts a false candidate whose
  // "next byte" lies inside the following packet and is neither 00 nor FF.
  auto cut = make_packet(values(kBase + 64), 3, false, false);
  cut.resize(9);
  append(cut);
  // Payload full of 00 and FF bytes that look like frame starts: harmless once aligned.
  PacketValues tricky = values(kBase + 128);
  tricky.ln[0] = 0xFF00;
  tricky.wr[0] = 0x00FF;
  tricky.mag[0] = -1;
  append(make_packet(tricky, 3, false, false));
  append(make_packet(values(kBase + 192), 3, false, false));
  session.on_bytes_in(bytes, 0);
  session.finish(0);
  const auto ln = sink.of(static_cast<std::size_t>(sink.index_of("/accel_ln")));
  ASSERT_EQ(ln.size(), 3u);
  EXPECT_EQ(ln[1].acc.x(), 0xFF00);
  EXPECT_EQ(ln[1].lost_before, 1u);  // the truncated packet is counted as lost
  EXPECT_EQ(ln[2].lost_before, 0u);
  EXPECT_EQ(session.stats().rejected_bytes, 9u);
  EXPECT_EQ(session.stats().resyncs, 1u);
  EXPECT_EQ(session.stats().lost_samples, 2u);  // one packet, two streams
}

TEST(Shimmer3Session, EveryGarbageByteIsAccountedFor) {
  RecordingSink sink;
  SessionOptions options;
  options.hints["inquiry"] = shimmer3::hex_text(make_inquiry(64, false, false, 2, 0));
  Shimmer3Session session(sink, options);
  std::mt19937 rng(7);
  std::vector<std::uint8_t> bytes(4096);
  for (auto& b : bytes) b = static_cast<std::uint8_t>(rng() % 7 == 0 ? 0 : rng());
  session.on_bytes_in(bytes, 0);
  // Without a CRC random bytes can pass the next-byte check; what matters is that everything not
  // taken as a frame is counted.
  const DecodeStats& s = session.stats();
  EXPECT_EQ(s.bytes, 4096u);
  EXPECT_GT(s.rejected_bytes, 0u);
  EXPECT_LE(s.rejected_bytes + 22 * s.data_frames, 4096u);
}

TEST(Shimmer3Session, CrcRejectsCorruptedPackets) {
  Handshake h;
  h.host(hex("8b 02"));
  std::vector<std::uint8_t> ack = {0xFF};
  std::uint8_t c[2];
  write_crc(ack, 2, c);
  ack.insert(ack.end(), c, c + 2);
  h.device(ack);
  ASSERT_EQ(h.session.crc_bytes(), 2);
  h.host(hex("01"));
  h.device(make_inquiry(64, false, false, 2, 2));
  h.host(hex("07"));
  h.device(ack);
  ASSERT_TRUE(h.session.streaming());
  std::vector<std::uint8_t> bytes;
  for (int k = 0; k < 6; ++k) {
    auto p = make_packet(values(0x0A0B0Cu + 64u * static_cast<unsigned>(k), k), 3, false, false, 2);
    if (k == 2) p[6] ^= 0x10;  // one flipped bit
    bytes.insert(bytes.end(), p.begin(), p.end());
  }
  bytes.push_back(0x00);
  h.device(bytes);
  const auto ln = h.sink.of(static_cast<std::size_t>(h.sink.index_of("/accel_ln")));
  ASSERT_EQ(ln.size(), 5u);
  EXPECT_EQ(ln[2].lost_before, 1u);
  EXPECT_GE(h.session.stats().bad_checksum, 1u);
  for (std::size_t i = 0; i < ln.size(); ++i) {
    const int k = static_cast<int>(i < 2 ? i : i + 1);
    EXPECT_EQ(ln[i].acc, core::Vec3(2000 + k, 2100 + k, 3000 - k));
  }
}

TEST(Shimmer3Session, WithoutCrcACorruptTimestampCostsOnePacketNotTwoSeconds) {
  RecordingSink sink;
  SessionOptions options;
  options.hints["inquiry"] = shimmer3::hex_text(make_inquiry(64, false, false, 2));
  options.hints["timestamp-bytes"] = "2";
  Shimmer3Session session(sink, options);
  std::vector<std::uint8_t> bytes;
  for (int k = 0; k < 6; ++k) {
    std::uint32_t ts = 0x0A0Bu + 64u * static_cast<unsigned>(k);
    if (k == 2) ts ^= 0x8000;  // bit 15 flipped on the link, payload intact
    const auto p = make_packet(values(ts, k), 2, false, false);
    bytes.insert(bytes.end(), p.begin(), p.end());
  }
  session.on_bytes_in(bytes, 0);
  session.finish(0);
  const auto ln = sink.of(static_cast<std::size_t>(sink.index_of("/accel_ln")));
  ASSERT_EQ(ln.size(), 5u);
  EXPECT_DOUBLE_EQ(ln[2].t, 3 * 64 / 32768.0);
  EXPECT_EQ(ln[2].lost_before, 1u);
  EXPECT_DOUBLE_EQ(ln[4].t, 5 * 64 / 32768.0);
  EXPECT_EQ(session.timestamp_stats().corrupt, 1u);
  EXPECT_EQ(session.stats().lost_samples, 2u);
}

TEST(Shimmer3Session, TwoDamagedTimestampsInARow) {
  RecordingSink sink;
  SessionOptions options;
  options.hints["inquiry"] = shimmer3::hex_text(make_inquiry(64, false, false, 2));
  options.hints["timestamp-bytes"] = "2";
  Shimmer3Session session(sink, options);
  std::vector<std::uint8_t> bytes;
  for (int k = 0; k < 8; ++k) {
    std::uint32_t ts = 0x0A0Bu + 64u * static_cast<unsigned>(k);
    if (k == 3) ts ^= 0x2000;
    if (k == 4) ts ^= 0x4000;
    const auto p = make_packet(values(ts, k), 2, false, false);
    bytes.insert(bytes.end(), p.begin(), p.end());
  }
  session.on_bytes_in(bytes, 0);
  session.finish(0);
  const auto ln = sink.of(static_cast<std::size_t>(sink.index_of("/accel_ln")));
  ASSERT_EQ(ln.size(), 6u);
  for (std::size_t i = 0; i < ln.size(); ++i) {
    const int k = static_cast<int>(i < 3 ? i : i + 2);
    EXPECT_DOUBLE_EQ(ln[i].t, k * 64 / 32768.0);
    EXPECT_EQ(ln[i].acc.x(), 2000 + k);
  }
  EXPECT_EQ(ln[3].lost_before, 2u);
  EXPECT_EQ(session.stats().lost_samples, 4u);  // two packets, two streams
}

TEST(Shimmer3Session, InstreamResponsesBetweenPackets) {
  Handshake h;
  h.host(hex("01"));
  h.device(make_inquiry(64, false, false, 2));
  h.host(hex("07"));
  h.device(hex("ff"));
  std::vector<std::uint8_t> bytes;
  auto append = [&](const std::vector<std::uint8_t>& b) { bytes.insert(bytes.end(), b.begin(), b.end()); };
  append(make_packet(values(1000), 3, false, false));
  append(hex("ff 8a 71 12"));  // unsolicited status (dock change, §6)
  append(make_packet(values(1064), 3, false, false));
  h.host(hex("95"));  // GET_VBATT while streaming (§6 "safe while streaming")
  append(hex("ff 8a 94 24 0b 80"));
  append(make_packet(values(1128), 3, false, false));
  h.device(bytes);
  EXPECT_EQ(h.sink.samples.size(), 4u);  // the last packet waits for the byte after it
  EXPECT_EQ(h.session.last_status_byte(), 0x12);
  EXPECT_EQ(h.session.command_status(3), CommandStatus::kAnswered);
  // Without the FF prefix (A3 00, LS ≥ 0.15.4) the 8A follows the packet directly.
  h.host(hex("a3 00"));
  h.device(hex("ff"));  // confirms the last packet, then acks A3
  EXPECT_EQ(h.sink.samples.size(), 6u);
  EXPECT_EQ(h.session.command_status(4), CommandStatus::kAcked);
  EXPECT_EQ(h.session.stats().rejected_bytes, 0u);
  std::vector<std::uint8_t> more;
  auto p = make_packet(values(1192), 3, false, false);
  more.insert(more.end(), p.begin(), p.end());
  auto q = hex("8a 71 13");
  more.insert(more.end(), q.begin(), q.end());
  p = make_packet(values(1256), 3, false, false);
  more.insert(more.end(), p.begin(), p.end());
  h.device(more);
  h.session.finish(0);
  EXPECT_EQ(h.sink.samples.size(), 10u);
  EXPECT_EQ(h.session.last_status_byte(), 0x13);
  EXPECT_EQ(h.session.stats().rejected_bytes, 0u);
}

TEST(Shimmer3Session, BtStreamStopAckAppendedToTheLastPacket) {
  Handshake h;
  h.host(hex("2e"));
  h.device(hex("ff 2f 01 00 00 00 07 00"));
  h.host(hex("01"));
  h.device(make_inquiry(64, false, false, 2));
  h.host(hex("07"));
  h.device(hex("ff"));
  std::vector<std::uint8_t> bytes;
  for (int k = 0; k < 3; ++k) {
    auto p = make_packet(values(200u + 64u * static_cast<unsigned>(k), k), 2, false, false);
    bytes.insert(bytes.end(), p.begin(), p.end());
  }
  h.device(bytes);
  EXPECT_EQ(h.sink.samples.size(), 4u);  // the last packet waits for its confirmation
  h.host(hex("20"));
  // BtStream: `00 ts … FF` — the stop ack rides on the last packet (§6).
  auto last = make_packet(values(392, 3), 2, false, false);
  last.push_back(0xFF);
  h.device(last);
  EXPECT_EQ(h.sink.samples.size(), 8u);
  EXPECT_EQ(h.session.command_status(4), CommandStatus::kAcked);
  EXPECT_FALSE(h.session.streaming());
  EXPECT_EQ(h.session.stats().rejected_bytes, 0u);
}

TEST(Shimmer3Session, NackResolvesTheCommand) {
  Handshake h;
  h.host(hex("05 40 00"));
  h.device(hex("fe"));
  EXPECT_EQ(h.session.command_status(1), CommandStatus::kNacked);
  EXPECT_EQ(h.session.stats().device_errors, 1u);
  ASSERT_FALSE(h.sink.messages.empty());
  EXPECT_NE(h.sink.messages.back().find("SET_SAMPLING_RATE"), std::string::npos);
  EXPECT_EQ(h.session.sampling_ticks(), 0);
}

TEST(Shimmer3Session, SetSensorsInvalidatesTheLayoutUntilTheNextInquiry) {
  Handshake h;
  h.host(hex("01"));
  h.device(make_inquiry(64, false, false, 2));
  EXPECT_TRUE(h.session.has_layout());
  h.host(hex("08 80 10 00"));
  h.device(hex("ff"));
  EXPECT_FALSE(h.session.has_layout());
  std::vector<std::uint8_t> bytes = make_packet(values(0), 3, false, false);
  bytes.push_back(0);
  h.device(bytes);
  EXPECT_TRUE(h.sink.samples.empty());
  // Each byte is either rejected or (an FF) taken as an ack nobody asked for.
  EXPECT_EQ(h.session.stats().rejected_bytes + h.session.stats().unknown, bytes.size());
}

TEST(Shimmer3Session, TimestampPitfallsAreCountedNotFaked) {
  Handshake h;
  h.host(hex("2e"));
  h.device(hex("ff 2f 03 00 01 00 01 00"));  // LogAndStream 1.1.0: invalid zero records happen
  h.host(hex("01"));
  h.device(make_inquiry(64, false, false, 2));
  std::vector<std::uint8_t> bytes;
  for (std::uint32_t ts : {5000u, 5064u, 0u, 5128u, 5128u, 5192u, 5128u, 5256u, 5320u}) {
    auto p = make_packet(values(ts), 3, false, false);
    bytes.insert(bytes.end(), p.begin(), p.end());
  }
  h.device(bytes);
  h.session.finish(0);
  const auto ln = h.sink.of(static_cast<std::size_t>(h.sink.index_of("/accel_ln")));
  ASSERT_EQ(ln.size(), 6u);
  EXPECT_DOUBLE_EQ(ln.back().t, 320 / 32768.0);
  for (const auto& s : ln) EXPECT_EQ(s.lost_before, 0u);
  EXPECT_EQ(h.session.timestamp_stats().invalid_zero, 1u);
  EXPECT_EQ(h.session.timestamp_stats().duplicates, 1u);
  EXPECT_EQ(h.session.timestamp_stats().reordered, 1u);
  EXPECT_EQ(h.session.stats().bad_length, 3u);
}

TEST(Shimmer3Session, SplitPointsDoNotChangeTheResult) {
  // A raw stream decodes the same however it is cut into reads.
  SessionOptions options;
  options.hints["inquiry"] = shimmer3::hex_text(make_inquiry(64, false, true, 2));
  std::vector<std::uint8_t> bytes;
  std::mt19937 rng(3);
  for (int k = 0; k < 200; ++k) {
    auto p = make_packet(values(64u * static_cast<unsigned>(k), k % 50), 3, false, true);
    if (k % 37 == 5) p.resize(p.size() / 2);
    if (k % 41 == 7) p[3 + rng() % 10] ^= 0xFF;
    bytes.insert(bytes.end(), p.begin(), p.end());
    if (k % 29 == 3) {
      const auto status = hex("ff 8a 71 10");
      bytes.insert(bytes.end(), status.begin(), status.end());
    }
  }
  RecordingSink whole_sink;
  Shimmer3Session whole(whole_sink, options);
  whole.on_bytes_in(bytes, 0);
  for (int trial = 0; trial < 20; ++trial) {
    RecordingSink sink;
    Shimmer3Session split(sink, options);
    std::size_t pos = 0;
    while (pos < bytes.size()) {
      const std::size_t n = std::min<std::size_t>(bytes.size() - pos, 1 + rng() % 40);
      split.on_bytes_in(std::span<const std::uint8_t>(bytes).subspan(pos, n), 0);
      pos += n;
    }
    ASSERT_EQ(sink.samples.size(), whole_sink.samples.size());
    for (std::size_t i = 0; i < sink.samples.size(); ++i) {
      EXPECT_EQ(sink.samples[i].acc, whole_sink.samples[i].acc);
      EXPECT_EQ(sink.samples[i].t, whole_sink.samples[i].t);
      EXPECT_EQ(sink.samples[i].lost_before, whole_sink.samples[i].lost_before);
    }
    EXPECT_EQ(split.stats().rejected_bytes, whole.stats().rejected_bytes);
    EXPECT_EQ(split.stats().frames, whole.stats().frames);
    EXPECT_EQ(split.stats().lost_samples, whole.stats().lost_samples);
  }
}

TEST(Shimmer3Session, BadOptionsAreRefusedAtStartUp) {
  RecordingSink sink;
  SessionOptions imu;
  imu.hints["imu"] = "lsm9ds1";
  EXPECT_THROW(Shimmer3Session(sink, imu), std::invalid_argument);
  SessionOptions ts;
  ts.hints["timestamp-bytes"] = "4";
  EXPECT_THROW(Shimmer3Session(sink, ts), std::invalid_argument);
  SessionOptions inq;
  inq.hints["inquiry"] = shimmer3::hex_text(hex("ff 04 40 00"));
  EXPECT_THROW(Shimmer3Session(sink, inq), std::invalid_argument);
  SessionOptions unknown;
  unknown.hints["inquiry"] = shimmer3::hex_text(hex("ff 02 40 00 90 9b 39 08 01 01 7f"));
  EXPECT_THROW(Shimmer3Session(sink, unknown), std::invalid_argument);
}

}  // namespace
}  // namespace gaitd::drivers::shimmer3
