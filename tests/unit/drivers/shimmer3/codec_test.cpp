// Pure codec: protocol tables, CRC, inquiry, layout, calibration blocks, timestamp unwrap.
// Every worked example of docs/reference/shimmer3.md §1.4 is checked byte for byte.
#include "drivers/shimmer3/codec.hpp"

#include <cmath>
#include <gtest/gtest.h>

#include <boost/crc.hpp>
#include <random>
#include <numbers>

#include "drivers/shimmer3/crc.hpp"
#include "drivers/shimmer3/protocol.hpp"
#include "test_support.hpp"

namespace gaitd::drivers::shimmer3 {
namespace {

using testing::hex;

std::vector<std::uint8_t> with_crc(std::vector<std::uint8_t> bytes, int mode) {
  std::uint8_t c[2];
  write_crc(bytes, mode, c);
  bytes.insert(bytes.end(), c, c + mode);
  return bytes;
}

TEST(Shimmer3Crc, CSharpUnitTestVector) {
  // CS ShimmerReadDataPacketTest.cs: a data packet and its 2-byte CRC, LSB first (§1.2).
  const auto packet = hex("00 b6 f8 bb ff 80 00 01 80 00 01 ff 80 00 01 80 00 01");
  EXPECT_EQ(shimmer_crc(packet), 0x938A);
  EXPECT_TRUE(crc_matches(packet, hex("8a 93")));
  EXPECT_TRUE(crc_matches(packet, hex("8a")));
  EXPECT_FALSE(crc_matches(packet, hex("8a 92")));
  EXPECT_FALSE(crc_matches(packet, hex("8b")));
}

TEST(Shimmer3Crc, SimulatorResponsesIncludeTheAck) {
  // CS ShimmerLogAndStreamS3Simulator.cs in 1-byte CRC mode: the CRC covers from the FF ack on.
  EXPECT_EQ(with_crc(hex("ff 02 80 02 02 ff 01 08 00 01"), 1), hex("ff 02 80 02 02 ff 01 08 00 01 86"));
  EXPECT_EQ(with_crc(hex("ff 8a 71 21"), 1), hex("ff 8a 71 21 f4"));
  EXPECT_EQ(with_crc(hex("ff 8a 94 24 0b 80"), 1), hex("ff 8a 94 24 0b 80 61"));
}

TEST(Shimmer3Crc, AgreesWithBoostCrcOnEveryLength) {
  // The sliced implementation against the library's bit-exact CRC-16/CCITT (init 0xB0CA).
  std::mt19937 rng(5);
  for (std::size_t n = 0; n < 300; ++n) {
    std::vector<std::uint8_t> bytes(n);
    for (auto& b : bytes) b = static_cast<std::uint8_t>(rng());
    boost::crc_optimal<16, 0x1021, 0xB0CA, 0, false, false> reference;
    reference.process_bytes(bytes.data(), bytes.size());
    if (n % 2 != 0) reference.process_byte(0);
    EXPECT_EQ(shimmer_crc(bytes), reference.checksum()) << n;
  }
}

TEST(Shimmer3Crc, OddLengthIsPaddedWithZero) {
  const auto odd = hex("ff 8a 71");
  auto padded = odd;
  padded.push_back(0);
  EXPECT_EQ(shimmer_crc(odd), shimmer_crc(padded));
}

TEST(Shimmer3Protocol, CommandArgumentCounts) {
  EXPECT_EQ(command_shape(op::kInquiry).fixed_args, 0);
  EXPECT_EQ(command_shape(op::kSetSamplingRate).fixed_args, 2);
  EXPECT_EQ(command_shape(op::kGetDaughterCardId).fixed_args, 2);
  EXPECT_EQ(command_shape(op::kSetSensors).fixed_args, 3);
  EXPECT_EQ(command_shape(op::kSetConfigBytes).fixed_args, 4);
  EXPECT_EQ(command_shape(op::kSetWrAccelCal).fixed_args, 21);
  EXPECT_EQ(command_shape(0x8F).fixed_args, 8);  // SET_RWC
  EXPECT_EQ(command_shape(op::kSetCrc).fixed_args, 1);
  EXPECT_EQ(command_shape(0x6D, kFwBtStream).fixed_args, 3);
  EXPECT_EQ(command_shape(0x6D, kFwLogAndStream).fixed_args, 8);
  EXPECT_EQ(command_shape(0x79).length_index, 0);  // SET_SHIMMERNAME: len + string
  EXPECT_EQ(command_shape(0x61).length_index, 2);  // SET_EXG_REGS: chip, start, len, data
  EXPECT_FALSE(command_shape(0xEE).known);
}

TEST(Shimmer3Protocol, ResponseLengths) {
  const std::vector<std::uint8_t> none;
  EXPECT_EQ(response_payload_length(rsp::kSamplingRate, none, kHwShimmer3, 3), 2u);
  EXPECT_EQ(response_payload_length(rsp::kFwVersion, none, kHwShimmer3, 3), 6u);
  EXPECT_EQ(response_payload_length(rsp::kAllCalibration, none, kHwShimmer3, 3), 84u);
  // Inquiry: 8 + N on Shimmer3, 11 + N on Shimmer3R (§3.2).
  EXPECT_FALSE(response_payload_length(rsp::kInquiry, hex("40 00 01 ff 01"), kHwShimmer3, 3));
  EXPECT_EQ(response_payload_length(rsp::kInquiry, hex("40 00 01 ff 01 09 05"), kHwShimmer3, 3), 13u);
  EXPECT_EQ(response_payload_length(rsp::kInquiry, hex("40 00 01 02 03 04 05 06 07 02"), kHwShimmer3R, 3), 13u);
  // Length-prefixed: daughter card id, names; calib dump has len, offL, offH.
  EXPECT_EQ(response_payload_length(rsp::kDaughterCardId, hex("03"), kHwShimmer3, 3), 4u);
  EXPECT_EQ(response_payload_length(0x99, hex("10"), kHwShimmer3, 3), 19u);
  EXPECT_EQ(response_payload_length(0x6E, none, kHwShimmer3, kFwBtStream), 3u);
  EXPECT_EQ(response_payload_length(0x6E, none, kHwShimmer3, kFwLogAndStream), 8u);
  EXPECT_EQ(response_payload_length(0x77, none, kHwShimmer3, 3), kUnknownLength);
  EXPECT_EQ(instream_payload_length(rsp::kInstreamStatus, none), 1u);
  EXPECT_EQ(instream_payload_length(rsp::kInstreamVbatt, none), 3u);
  EXPECT_EQ(instream_payload_length(rsp::kInstreamDir, hex("04")), 5u);
  EXPECT_EQ(expected_response(op::kGetStatus).type, ResponseKind::kInstream);
  EXPECT_EQ(expected_response(op::kGetShimmerVersion).opcode, rsp::kShimmerVersion);
  EXPECT_EQ(expected_response(op::kSetSensors).type, ResponseKind::kAckOnly);
}

TEST(Shimmer3Protocol, SamplingRateWorkedExamples) {
  // PYS test_bt_commands: 64 ticks = 512 Hz, SET 512 Hz = 05 40 00; FW default 640 = 51.2 Hz (§2).
  EXPECT_EQ(rate_to_ticks(512.0), 64);
  EXPECT_EQ(rate_to_ticks(51.2), 640);
  EXPECT_DOUBLE_EQ(ticks_to_rate(0x0040), 512.0);
  EXPECT_EQ(rate_to_ticks(100.0), 328);  // round(327.68)
  EXPECT_EQ(rate_to_ticks(0.0), 0);
  EXPECT_EQ(rate_to_ticks(1e6), 0);
}

TEST(Shimmer3Protocol, FirmwareVersionRules) {
  const FirmwareVersion ls{kFwLogAndStream, 0, 16, 9};  // CS simulator: ff 2f 03 00 00 00 10 09
  EXPECT_EQ(ls.name(), "LogAndStream 0.16.9");
  EXPECT_EQ(ls.timestamp_bytes(), 3);
  EXPECT_TRUE(ls.supports_crc());
  EXPECT_FALSE(ls.supports_nack());
  const FirmwareVersion bts{kFwBtStream, 0, 7, 0};
  EXPECT_EQ(bts.timestamp_bytes(), 2);
  EXPECT_FALSE(bts.supports_crc());
  EXPECT_EQ((FirmwareVersion{kFwBtStream, 0, 7, 3}).timestamp_bytes(), 3);
  EXPECT_EQ((FirmwareVersion{kFwLogAndStream, 0, 5, 3}).timestamp_bytes(), 2);
  EXPECT_EQ((FirmwareVersion{kFwLogAndStream, 0, 5, 4}).timestamp_bytes(), 3);
  EXPECT_EQ((FirmwareVersion{kFwSdLog, 0, 11, 4}).timestamp_bytes(), 2);
  EXPECT_EQ((FirmwareVersion{kFwSdLog, 0, 11, 5}).timestamp_bytes(), 3);
}

TEST(Shimmer3Protocol, ImuDetectionAndRangeCodes) {
  // CS simulator expansion board ff 65 03 30 04 02 = SR48-4-2: new IMU (SR48 rev ≥ 3, §4).
  EXPECT_TRUE(daughter_card_has_new_imu(48, 4, 2, kHwShimmer3));
  EXPECT_FALSE(daughter_card_has_new_imu(31, 5, 0, kHwShimmer3));
  EXPECT_TRUE(daughter_card_has_new_imu(31, 6, 0, kHwShimmer3));
  EXPECT_TRUE(daughter_card_has_new_imu(31, 1, 171, kHwShimmer3));
  EXPECT_TRUE(daughter_card_has_new_imu(0, 0, 0, kHwShimmer3R));
  // LSM303AH FS codes 0,2,3,1 for ±2/4/8/16 g; DLHC 0..3 (§1.3 gotcha).
  EXPECT_EQ(wr_range_code(8, ImuGeneration::kLsm303dlhc), 2);
  EXPECT_EQ(wr_range_code(8, ImuGeneration::kLsm303ahtr), 3);
  EXPECT_EQ(wr_range_code(16, ImuGeneration::kLsm303ahtr), 1);
  EXPECT_EQ(wr_range_code(4, ImuGeneration::kLsm303ahtr), 2);
  EXPECT_FALSE(wr_range_code(6, ImuGeneration::kLsm303dlhc));
  EXPECT_EQ(wr_range_g(1, ImuGeneration::kLsm303ahtr), 16);
  EXPECT_EQ(wr_range_g(1, ImuGeneration::kLsm303dlhc), 4);
  // 512 Hz needs 1.344 kHz on the DLHC (400 Hz is too slow) and 800 Hz on the AH.
  EXPECT_EQ(wr_rate_code(512, ImuGeneration::kLsm303dlhc), 9);
  EXPECT_EQ(wr_rate_code(100, ImuGeneration::kLsm303dlhc), 5);
  EXPECT_EQ(wr_rate_code(512, ImuGeneration::kLsm303ahtr), 7);
  EXPECT_EQ(mag_rate_code(512, ImuGeneration::kLsm303dlhc), 7);
  EXPECT_EQ(mag_rate_code(512, ImuGeneration::kLsm303ahtr), 3);
  EXPECT_EQ(gyro_rate_divider(512), 14);  // 8 kHz / 15 = 533 Hz
}

TEST(Shimmer3Inquiry, PyshimmerExample) {
  // PYS test: ff 02 40 00 01 ff 01 09 01 01 12 → 512 Hz, config 01 FF 01 09, 1 channel 0x12 (§1.4).
  Expected<Inquiry> inquiry = parse_inquiry_response(hex("ff 02 40 00 01 ff 01 09 01 01 12"));
  ASSERT_TRUE(inquiry) << inquiry.error().message;
  EXPECT_EQ(inquiry->sampling_ticks, 64);
  EXPECT_EQ(inquiry->config[0], 0x01);
  EXPECT_EQ(inquiry->config[1], 0xFF);
  EXPECT_EQ(inquiry->config[2], 0x01);
  EXPECT_EQ(inquiry->config[3], 0x09);
  EXPECT_EQ(inquiry->buffer_size, 1);
  EXPECT_EQ(inquiry->channels, hex("12"));
  Expected<PacketLayout> layout = make_layout(inquiry->channels, 3, false);
  ASSERT_TRUE(layout);
  EXPECT_EQ(layout->size, 1u + 3u + 2u);
}

TEST(Shimmer3Inquiry, SimulatorExampleWithoutChannels) {
  // CS simulator: ff 02 80 02 02 ff 01 08 00 01 86 — 51.2 Hz, no channels, 1-byte CRC.
  Expected<Inquiry> inquiry = parse_inquiry_response(hex("ff 02 80 02 02 ff 01 08 00 01 86"));
  ASSERT_TRUE(inquiry);
  EXPECT_EQ(inquiry->sampling_ticks, 640);
  EXPECT_DOUBLE_EQ(ticks_to_rate(inquiry->sampling_ticks), 51.2);
  EXPECT_TRUE(inquiry->channels.empty());
  // Without the ack, too.
  EXPECT_TRUE(parse_inquiry_response(hex("02 80 02 02 ff 01 08 00 01")));
  EXPECT_FALSE(parse_inquiry_response(hex("ff 04 40 00")));
  EXPECT_FALSE(parse_inquiry_response(hex("ff 02 80 02 02 ff 01 08 05 01 00")));  // 5 ids announced, 1 present
  EXPECT_FALSE(parse_inquiry_response(hex("ff 02 00 00 02 ff 01 08 00 01")));     // zero divider
}

TEST(Shimmer3Inquiry, DefaultConfigExampleGives24BytePackets) {
  // §1.4 default config: LN accel + VBATT + gyro + mag; 00 | ts3 | LN VBATT (LE) | G (BE) | M x z y (BE).
  Expected<Inquiry> inquiry =
      parse_inquiry_response(hex("FF 02 80 02 50 9B 39 08 0A 01 00 01 02 03 0A 0B 0C 07 09 08"));
  ASSERT_TRUE(inquiry);
  Expected<PacketLayout> layout = make_layout(inquiry->channels, 3, false);
  ASSERT_TRUE(layout) << layout.error().message;
  EXPECT_EQ(layout->size, 24u);
  EXPECT_TRUE(layout->ln_accel.present);
  EXPECT_TRUE(layout->gyro.present);
  EXPECT_TRUE(layout->mag.present);
  EXPECT_FALSE(layout->wr_accel.present);
  EXPECT_EQ(layout->ln_accel.axis[0].offset, 4);
  EXPECT_EQ(layout->gyro.axis[0].offset, 12);
  EXPECT_EQ(layout->gyro.axis[0].type, ChannelType::kI16Be);
  // Mag ids 07 09 08: X at 18, Z at 20, Y at 22, big-endian on the DLHC.
  EXPECT_EQ(layout->mag.axis[0].offset, 18);
  EXPECT_EQ(layout->mag.axis[2].offset, 20);
  EXPECT_EQ(layout->mag.axis[1].offset, 22);
  EXPECT_EQ(layout->mag.axis[0].type, ChannelType::kI16Be);
  Expected<PacketLayout> two = make_layout(inquiry->channels, 2, true);
  ASSERT_TRUE(two);
  EXPECT_EQ(two->size, 23u);
  EXPECT_EQ(two->mag.axis[0].type, ChannelType::kI16Le);
}

TEST(Shimmer3Inquiry, LayoutRejectsUnknownAndIncompleteChannels) {
  EXPECT_FALSE(make_layout(hex("00 01 02 7F"), 3, false));
  EXPECT_FALSE(make_layout(hex("00 01"), 3, false));
  EXPECT_FALSE(make_layout(hex("00 01 02 00"), 3, false));
  // Every known id has a size: BMP pressure is 3 bytes, ExG status 1.
  Expected<PacketLayout> layout = make_layout(hex("1B 1D 1E"), 3, false);
  ASSERT_TRUE(layout);
  EXPECT_EQ(layout->size, 4u + 3u + 1u + 3u);
}

TEST(Shimmer3Channels, ByteOrders) {
  const auto be = hex("FF 38");
  const auto le = hex("38 FF");
  EXPECT_EQ(read_channel(be.data(), ChannelType::kI16Be), -200);
  EXPECT_EQ(read_channel(le.data(), ChannelType::kI16Le), -200);
  EXPECT_EQ(read_channel(le.data(), ChannelType::kU16Le), 0xFF38);
  const auto u24 = hex("80 00 01");
  EXPECT_EQ(read_channel(u24.data(), ChannelType::kI24Be), -0x7FFFFF);
  EXPECT_EQ(read_channel(u24.data(), ChannelType::kU24Be), 0x800001);
}

TEST(Shimmer3Calibration, ParsesTheSimulatorDumpRecord) {
  // CS simulator calib dump, record id 2 (analog accel, range 0): b = (2108, 2079, 2085),
  // K = (83, 83, 84), R = [[0.01, −1, 0], [−1, 0.01, 0], [−0.02, −0.01, −1]] (§5.4). Big-endian (§5.2).
  const auto bytes = hex("08 3C 08 1F 08 25  00 53 00 53 00 54  01 9C 00 9C 01 00 FE FF 9C");
  ASSERT_EQ(bytes.size(), kCalBlockSize);
  std::optional<CalBlock> block = parse_cal_block(std::span<const std::uint8_t, kCalBlockSize>(bytes.data(), 21));
  ASSERT_TRUE(block);
  Expected<core::IntrinsicCalibration> cal = to_intrinsic(*block, CalSensor::kLnAccel);
  ASSERT_TRUE(cal);
  EXPECT_EQ(cal->offset, core::Vec3(2108, 2079, 2085));
  EXPECT_EQ(cal->sensitivity, core::Vec3(83, 83, 84));
  core::Mat3 r;
  r << 0.01, -1, 0, -1, 0.01, 0, -0.02, -0.01, -1;
  EXPECT_TRUE(cal->alignment.isApprox(r, 1e-12));
  EXPECT_TRUE(cal->from_device);
  std::array<std::uint8_t, kCalBlockSize> round_trip{};
  write_cal_block(*block, round_trip);
  EXPECT_TRUE(std::equal(round_trip.begin(), round_trip.end(), bytes.begin()));
}

TEST(Shimmer3Calibration, ErasedBlocksMeanDefaults) {
  std::array<std::uint8_t, kCalBlockSize> ff{};
  ff.fill(0xFF);
  std::array<std::uint8_t, kCalBlockSize> zero{};
  EXPECT_FALSE(parse_cal_block(ff));
  EXPECT_FALSE(parse_cal_block(zero));
  // A zero sensitivity or singular alignment is refused, not divided by.
  CalBlock bad = default_cal_block(CalSensor::kLnAccel, ImuGeneration::kLsm303dlhc, 0);
  bad.sensitivity[1] = 0;
  EXPECT_FALSE(to_intrinsic(bad, CalSensor::kLnAccel));
  bad = default_cal_block(CalSensor::kLnAccel, ImuGeneration::kLsm303dlhc, 0);
  bad.alignment = {};
  EXPECT_FALSE(to_intrinsic(bad, CalSensor::kLnAccel));
}

TEST(Shimmer3Calibration, DefaultsOfSection53) {
  using G = ImuGeneration;
  core::IntrinsicCalibration ln = default_calibration(CalSensor::kLnAccel, G::kLsm303dlhc, 0);
  EXPECT_EQ(ln.offset, core::Vec3(2047, 2047, 2047));
  EXPECT_EQ(ln.sensitivity, core::Vec3(83, 83, 83));
  EXPECT_FALSE(ln.from_device);
  core::Mat3 kionix;
  kionix << 0, -1, 0, -1, 0, 0, 0, 0, -1;
  EXPECT_EQ(ln.alignment, kionix);
  EXPECT_EQ(default_calibration(CalSensor::kLnAccel, G::kLsm303ahtr, 0).offset, core::Vec3(2253, 2253, 2253));
  EXPECT_EQ(default_calibration(CalSensor::kLnAccel, G::kLsm303ahtr, 0).sensitivity.x(), 92);
  // WR: DLHC ±8 g (code 2) = 408; AHTR ±8 g is code 3 on the wire = 418.
  EXPECT_EQ(default_calibration(CalSensor::kWrAccel, G::kLsm303dlhc, 2).sensitivity.x(), 408);
  EXPECT_EQ(default_calibration(CalSensor::kWrAccel, G::kLsm303ahtr, 3).sensitivity.x(), 418);
  EXPECT_EQ(default_calibration(CalSensor::kWrAccel, G::kLsm303ahtr, 1).sensitivity.x(), 209);
  core::Mat3 ah;
  ah << 0, -1, 0, 1, 0, 0, 0, 0, -1;
  EXPECT_EQ(default_calibration(CalSensor::kWrAccel, G::kLsm303ahtr, 0).alignment, ah);
  // Gyro ±500 dps: 65.5 LSB/(deg/s) → LSB per rad/s.
  EXPECT_NEAR(default_calibration(CalSensor::kGyro, G::kLsm303dlhc, 1).sensitivity.x(), 65.5 * 180.0 / std::numbers::pi,
              1e-9);
  // Mag DLHC gain 1: X = Y = 1100, Z = 980; AHTR 667.
  EXPECT_EQ(default_calibration(CalSensor::kMag, G::kLsm303dlhc, 1).sensitivity, core::Vec3(1100, 1100, 980));
  EXPECT_EQ(default_calibration(CalSensor::kMag, G::kLsm303dlhc, 7).sensitivity, core::Vec3(230, 230, 205));
  EXPECT_EQ(default_calibration(CalSensor::kMag, G::kLsm303ahtr, 0).sensitivity, core::Vec3(667, 667, 667));
}

TEST(Shimmer3Timestamps, UnwrapsTwoAndThreeByteCounters) {
  using K = TimestampUnwrapper::Kind;
  TimestampUnwrapper u;
  u.configure(2, 64);
  EXPECT_EQ(u.next(65536 - 64).kind, K::kFirst);
  auto r = u.next(0);  // a genuine zero on the grid of a valid firmware
  EXPECT_EQ(r.kind, K::kForward);
  EXPECT_EQ(r.ticks - u.first_ticks(), 64u);
  r = u.next(64 * 4);  // three packets missing
  EXPECT_EQ(r.lost, 3u);
  EXPECT_EQ(r.ticks - u.first_ticks(), 64u * 5);

  TimestampUnwrapper v;
  v.configure(3, 64);
  v.next((1u << 24) - 32);
  r = v.next(32);
  EXPECT_EQ(r.kind, K::kForward);
  EXPECT_EQ(r.ticks - v.first_ticks(), 64u);
  EXPECT_EQ(r.lost, 0u);
}

TEST(Shimmer3Timestamps, TheHostClockOverrulesAWrapThatCannotHaveHappened) {
  // 512 Hz on a 2-byte counter (2 s range); the host reads every packet 1/512 s after the last.
  using K = TimestampUnwrapper::Kind;
  constexpr std::int64_t kPeriodNs = 1'000'000'000 / 512;
  const auto host = [](int k) { return std::int64_t{5'000'000'000} + k * kPeriodNs; };
  const auto raw = [](int k) { return static_cast<std::uint32_t>((1000 + 64 * k) % 65536); };

  // A packet 21 periods late: the counter's rule alone reads it as a wrap (+1003 samples lost) ...
  TimestampUnwrapper blind;
  blind.configure(2, 64);
  for (int k = 0; k <= 100; ++k) blind.next(raw(k));
  EXPECT_EQ(blind.next(raw(100 - 21)).lost, 65536u / 64 - 22);
  // ... which the host clock refutes: 2 ms passed, not 2 s. Dropped, counted; the stream goes on.
  TimestampUnwrapper u;
  u.configure(2, 64);
  for (int k = 0; k <= 100; ++k) u.next(raw(k), host(k));
  EXPECT_EQ(u.next(raw(100 - 21), host(101)).kind, K::kContradicted);
  auto r = u.next(raw(102), host(102));
  EXPECT_EQ(r.kind, K::kForward);
  EXPECT_EQ(r.lost, 1u);
  EXPECT_EQ(r.ticks - u.first_ticks(), 64u * 102);

  // A real 1.5 s dropout (longer than half the counter range) is still a gap: the host saw it pass.
  r = u.next(raw(102 + 768), host(102 + 768));
  EXPECT_EQ(r.kind, K::kForward);
  EXPECT_EQ(r.lost, 767u);
  // Even when the bytes before it waited up to half a second in a buffer.
  r = u.next(raw(870 + 700), host(870 + 700) - 500'000'000);
  EXPECT_EQ(r.lost, 699u);

  // A 3-byte counter that went back and stays back (a reset without START_STREAMING): after
  // kMaxContradicted packets a new run, continuing the timeline without a loss claim.
  TimestampUnwrapper reset;
  reset.configure(3, 64);
  for (int k = 0; k <= 600; ++k) reset.next(5'000'000u + 64u * static_cast<std::uint32_t>(k), host(k));
  const std::uint64_t before = reset.next(5'000'000u + 64u * 601u, host(601)).ticks;
  std::uint32_t contradicted = 0;
  for (int k = 0; k < 200; ++k) {
    r = reset.next(1000u + 64u * static_cast<std::uint32_t>(k), host(602 + k));
    if (r.kind == K::kContradicted) {
      ++contradicted;
      continue;
    }
    EXPECT_EQ(r.kind, K::kForward);
    EXPECT_EQ(r.lost, 0u);
    EXPECT_EQ(r.ticks, before + 64u * static_cast<std::uint64_t>(k - static_cast<int>(contradicted) + 1)) << k;
  }
  EXPECT_EQ(contradicted, TimestampUnwrapper::kMaxContradicted);

  // Without a real clock (host time 0: a raw file) the counter's rule stands.
  TimestampUnwrapper file;
  file.configure(2, 64);
  for (int k = 0; k <= 100; ++k) file.next(raw(k), 0);
  EXPECT_EQ(file.next(raw(100 - 21), 0).kind, K::kForward);
}

TEST(Shimmer3Timestamps, DuplicatesAndReorderingAreNotWraps) {
  using K = TimestampUnwrapper::Kind;
  TimestampUnwrapper u;
  u.configure(3, 64);
  u.next(1000);
  u.next(1064);
  EXPECT_EQ(u.next(1064).kind, K::kDuplicate);
  EXPECT_EQ(u.next(1000).kind, K::kReordered);  // not a +512 s wrap
  auto r = u.next(1128);
  EXPECT_EQ(r.kind, K::kForward);
  EXPECT_EQ(r.lost, 0u);
  EXPECT_EQ(r.ticks - u.first_ticks(), 128u);
}

TEST(Shimmer3Timestamps, AThreeByteZeroIsAnUnstampedRecordNotAWrap) {
  // shimmer3.md §2 "Unwrap": a 3-byte record is never stamped 0 (any firmware), so 00 00 00 is an
  // invalid record unless the last one was within a second of the wrap.
  using K = TimestampUnwrapper::Kind;
  TimestampUnwrapper u;
  u.configure(3, 64);
  EXPECT_EQ(u.next(0).kind, K::kFirst);  // a stream may open on zero: nothing contradicts it
  u.next(5000);
  EXPECT_EQ(u.next(0).kind, K::kInvalidZero);  // as a wrap it would add 512 s to the rest
  auto r = u.next(5064);
  EXPECT_EQ(r.kind, K::kForward);
  EXPECT_EQ(r.lost, 0u);
  EXPECT_EQ(r.ticks - u.first_ticks(), 5064u);

  // A wrap landing on zero: the predecessor sits at the top of the range.
  TimestampUnwrapper v;
  v.configure(3, 64);
  v.next((1u << 24) - 64);
  r = v.next(0);
  EXPECT_EQ(r.kind, K::kForward);
  EXPECT_EQ(r.ticks - v.first_ticks(), 64u);
  EXPECT_EQ(r.lost, 0u);

  // The rule is the 3-byte counter's: the 2-byte one wraps every 2 s, and any stall can cross it.
  TimestampUnwrapper w;
  w.configure(2, 640);
  w.next(30000);
  r = w.next(0);
  EXPECT_EQ(r.kind, K::kForward);
  EXPECT_EQ(r.ticks - w.first_ticks(), 65536u - 30000u);

  // Only an exact zero is exempt: 1 after a mid-range value is a wrap (forward is the default).
  TimestampUnwrapper x;
  x.configure(3, 64);
  x.next(123456);
  r = x.next(1);
  EXPECT_EQ(r.kind, K::kForward);
  EXPECT_EQ(r.ticks - x.first_ticks(), (1u << 24) - 123456u + 1u);
}

TEST(Shimmer3Timestamps, VerificationDropsCorruptTimestampsAndKeepsRealGaps) {
  using K = TimestampUnwrapper::Kind;
  using H = TimestampUnwrapper::Step::Held;
  TimestampUnwrapper u;
  u.configure(2, 64);
  u.set_verify(true);
  u.next(1000);
  EXPECT_EQ(u.push(1064).current.kind, K::kForward);
  // One flipped timestamp bit (0x4000): held, then proved wrong by the next packet.
  EXPECT_EQ(u.push(1128 + 0x4000).current.kind, K::kHeld);
  auto step = u.push(1192);
  EXPECT_EQ(step.held, H::kDrop);
  EXPECT_EQ(step.current.kind, K::kHeld);  // two periods on: itself waits for confirmation
  step = u.push(1256);
  EXPECT_EQ(step.held, H::kRelease);
  EXPECT_EQ(step.held_result.lost, 1u);  // the corrupt packet's slot
  EXPECT_EQ(step.held_result.ticks - u.first_ticks(), 192u);
  EXPECT_EQ(step.current.kind, K::kForward);
  // Two damaged timestamps in a row, the second less far ahead: both are dropped, nothing jumps.
  // (Both far ahead in increasing order cannot be told from two gaps here; the framer's alignment
  // check refuses the first of them, see Shimmer3Session.TwoDamagedTimestampsInARow.)
  EXPECT_EQ(u.push(1320 + 0x4000).current.kind, K::kHeld);
  step = u.push(1384 + 0x2000);
  EXPECT_EQ(step.held, H::kDrop);
  EXPECT_EQ(step.current.kind, K::kHeld);
  step = u.push(1448);
  EXPECT_EQ(step.held, H::kDrop);
  EXPECT_EQ(step.current.kind, K::kHeld);
  step = u.push(1512);
  EXPECT_EQ(step.held, H::kRelease);
  EXPECT_EQ(step.held_result.lost, 2u);
  EXPECT_EQ(step.held_result.ticks - u.first_ticks(), 448u);
  EXPECT_EQ(step.current.ticks - u.first_ticks(), 512u);
  // A real gap of 12 packets: held, then confirmed by the next packet.
  EXPECT_EQ(u.push(1512 + 13 * 64).current.kind, K::kHeld);
  step = u.push(1512 + 14 * 64);
  EXPECT_EQ(step.held, H::kRelease);
  EXPECT_EQ(step.held_result.lost, 12u);
  EXPECT_EQ(step.held_result.ticks - u.first_ticks(), 512u + 13 * 64);
  EXPECT_EQ(step.current.kind, K::kForward);
  EXPECT_EQ(step.current.lost, 0u);
  // Within a quarter period of the grid is jitter; further off is held. Half a period off, the next
  // packet falls into the same sample slot: the held one was damaged.
  EXPECT_EQ(u.push(1512 + 15 * 64 + 8).current.kind, K::kForward);
  EXPECT_EQ(u.push(1512 + 16 * 64 + 40).current.kind, K::kHeld);
  step = u.push(1512 + 17 * 64);
  EXPECT_EQ(step.held, H::kDrop);
  EXPECT_EQ(step.current.kind, K::kHeld);
  step = u.push(1512 + 18 * 64);
  EXPECT_EQ(step.held, H::kRelease);
  EXPECT_EQ(step.held_result.lost, 1u);
}

TEST(Shimmer3Timestamps, ReleasedOffGridTimestampIsPutOnItsSlot) {
  using H = TimestampUnwrapper::Step::Held;
  TimestampUnwrapper u;
  u.configure(2, 64);
  u.set_verify(true);
  u.next(6400);
  // Bit 5 cleared: half a period early. Nothing contradicts it, so it is kept, on its slot, and the
  // next packet is not charged a loss.
  EXPECT_EQ(u.push(6400 + 32).current.kind, TimestampUnwrapper::Kind::kHeld);
  auto step = u.push(6400 + 128);
  EXPECT_EQ(step.held, H::kRelease);
  EXPECT_EQ(step.held_result.ticks - u.first_ticks(), 64u);
  EXPECT_EQ(step.held_result.lost, 0u);
  EXPECT_EQ(step.current.kind, TimestampUnwrapper::Kind::kForward);
  EXPECT_EQ(step.current.lost, 0u);
  EXPECT_EQ(step.current.ticks - u.first_ticks(), 128u);
}

TEST(Shimmer3Timestamps, VerifiedStreamHasNoLatencyOnAPerfectGrid) {
  TimestampUnwrapper u;
  u.configure(3, 64);
  u.set_verify(true);
  for (std::uint32_t k = 0; k < 100; ++k) {
    const auto step = u.push(500 + 64 * k);
    EXPECT_NE(step.current.kind, TimestampUnwrapper::Kind::kHeld);
    EXPECT_EQ(step.held, TimestampUnwrapper::Step::Held::kNone);
  }
}

TEST(Shimmer3Timestamps, RestartOpensANewRunWithoutLoss) {
  TimestampUnwrapper u;
  u.configure(2, 64);
  u.next(100);
  u.next(164);
  u.restart();
  auto r = u.next(50);  // Timer B restarted: would look like a reordering otherwise
  EXPECT_EQ(r.kind, TimestampUnwrapper::Kind::kForward);
  EXPECT_EQ(r.lost, 0u);
  EXPECT_GT(r.ticks, 164u);
}

}  // namespace
}  // namespace gaitd::drivers::shimmer3
