// XsensSession: what it learns from both directions of the link and the samples it emits.
#include <cmath>
#include <gtest/gtest.h>

#include "drivers/xsens_mti/session.hpp"
#include "xsens_test_util.hpp"

namespace gaitd::drivers::xsens {
namespace {

using namespace test;  // NOLINT(google-build-using-namespace)
namespace om = output_mode;
namespace os = output_settings;

constexpr std::uint32_t kLegacyId = 0x00300543;  // type nibble 3: MTi
constexpr std::uint32_t kMti100Id = 0x01700123;  // type nibble 7: 100-series, level 1: IMU

core::Vec3 acc_of(int i) {
  return {0.01 * i, -0.5, 9.8 + 0.001 * i};
}

TEST(XsensSession, LegacyStreamWithConfigurationAtItsHead) {
  // An .mtb-like raw stream: Configuration first (xbus.md §6), then MTData at 120 Hz (period 960).
  Bytes stream = configuration_frame(kLegacyId, 960, om::kCalibrated, os::kTimestampSampleCounter, 38);
  for (int i = 0; i < 10; ++i)
    append(stream, legacy_frame(static_cast<std::uint16_t>(65530 + i), acc_of(i), {0.1, 0.2, 0.3}, {0.4, 0.5, 0.6}));
  RecordingSink sink;
  XsensSession session(sink, {});
  session.on_bytes_in(stream, 1000);
  ASSERT_EQ(sink.streams.size(), 1u);
  const core::StreamInfo& info = sink.streams[0];
  EXPECT_EQ(info.name, "mti-00300543/acc");
  EXPECT_EQ(info.device, "mti-00300543");
  EXPECT_EQ(info.driver, "xsens-mti");
  EXPECT_EQ(info.accel.rate_hz, 120.0);
  EXPECT_EQ(info.accel.model, "ADXL206");
  EXPECT_DOUBLE_EQ(info.accel.range, 5 * core::kStandardGravity);
  EXPECT_TRUE(info.has_gyro);
  EXPECT_TRUE(info.has_mag);
  EXPECT_EQ(info.mag_unit, core::MagUnit::kArbitrary);
  EXPECT_EQ(info.counter_modulus, 65536u);
  EXPECT_EQ(info.accel_cal.sensitivity, core::Vec3::Ones());  // calibrated m/s²: identity
  ASSERT_EQ(sink.samples.size(), 10u);
  for (int i = 0; i < 10; ++i) {
    const core::RawSample& s = sink.samples[i];
    EXPECT_DOUBLE_EQ(s.t, i / 120.0);
    EXPECT_EQ(s.counter, 65530u + i);  // unwrapped across 65535 → 0
    EXPECT_EQ(s.lost_before, 0u);
    EXPECT_EQ(s.acc, acc_of(i).cast<float>().cast<double>());
    EXPECT_EQ(s.flags & core::kAccInCounts, 0u);
    EXPECT_NE(s.flags & core::kGyroValid, 0u);
    EXPECT_NE(s.flags & core::kMagValid, 0u);
    EXPECT_NE(s.flags & core::kCounterValid, 0u);
    EXPECT_EQ(s.host_ns, 1000);
  }
  EXPECT_EQ(session.device().id, "mti-00300543");
  EXPECT_EQ(session.stats().samples, 10u);
  EXPECT_EQ(session.stats().data_frames, 10u);
  EXPECT_EQ(session.stats().frames, 11u);
  EXPECT_EQ(session.stats().rejected_bytes, 0u);
}

TEST(XsensSession, LegacyWithoutConfigurationNeedsOptions) {
  Bytes stream;
  for (int i = 0; i < 3; ++i)
    append(stream, legacy_frame(static_cast<std::uint16_t>(i), acc_of(i), core::Vec3::Zero(), core::Vec3::Zero()));
  {
    RecordingSink sink;
    XsensSession session(sink, {});
    session.on_bytes_in(stream, 0);
    EXPECT_TRUE(sink.samples.empty());
    EXPECT_EQ(session.stats().unknown, 3u);
    ASSERT_EQ(sink.messages.size(), 1u);
    EXPECT_NE(sink.messages[0].find("--output-mode"), std::string::npos);
  }
  SessionOptions options;
  options.hints["output-mode"] = std::to_string(om::kCalibrated);
  options.hints["output-settings"] = std::to_string(os::kTimestampSampleCounter);
  RecordingSink sink;
  XsensSession session(sink, options);
  session.on_bytes_in(stream, 0);
  ASSERT_EQ(sink.samples.size(), 3u);
  EXPECT_EQ(sink.streams.at(0).name, "mti-00000000/acc");  // no DeviceID in the stream
  EXPECT_EQ(sink.streams.at(0).accel.rate_hz, 100.0);      // default period 1152
  EXPECT_DOUBLE_EQ(sink.samples[2].t, 0.02);
}

TEST(XsensSession, LegacyLostSamplesFromCounterJumps) {
  SessionOptions options;
  options.hints["output-mode"] = std::to_string(om::kCalibrated);
  options.hints["output-settings"] = std::to_string(os::kTimestampSampleCounter);
  RecordingSink sink;
  XsensSession session(sink, options);
  Bytes stream;
  for (std::uint16_t c : {10, 11, 14, 15, 20})
    append(stream, legacy_frame(c, acc_of(c), core::Vec3::Zero(), core::Vec3::Zero()));
  session.on_bytes_in(stream, 0);
  ASSERT_EQ(sink.samples.size(), 5u);
  EXPECT_EQ(sink.samples[2].lost_before, 2u);
  EXPECT_EQ(sink.samples[4].lost_before, 4u);
  EXPECT_DOUBLE_EQ(sink.samples[4].t, 0.10);
  EXPECT_EQ(sink.samples[4].counter, 20u);
  EXPECT_EQ(session.stats().lost_samples, 6u);
}

TEST(XsensSession, LearnsLegacyOutputFromHostRequestsAndEmptyAcks) {
  RecordingSink sink;
  XsensSession session(sink, {});
  auto host = [&](std::uint8_t m, const Bytes& payload) { session.on_bytes_out(make_frame(m, payload)); };
  auto device = [&](const Bytes& frame) { session.on_bytes_in(frame, 0); };
  host(mid::kGoToConfig, {});
  device(make_frame(mid::kGoToConfigAck));
  host(mid::kReqDid, {});
  device(make_frame(mid::kDeviceId, Bytes{0x00, 0x30, 0x05, 0x43}));
  host(mid::kOutputMode, Bytes{0x00, 0x02});
  device(make_frame(mid::kOutputModeAck));
  host(mid::kOutputSettings, Bytes{0x00, 0x00, 0x00, 0x01});
  device(make_frame(mid::kOutputSettingsAck));
  host(mid::kPeriod, Bytes{0x03, 0xC0});  // 960 → 120 Hz
  device(make_frame(mid::kPeriodAck));
  // Data still arriving from the previous configuration before GoToMeasurement is not decoded.
  device(legacy_frame(1, acc_of(1), core::Vec3::Zero(), core::Vec3::Zero()));
  EXPECT_EQ(session.frames_ignored_in_config(), 1u);
  host(mid::kGoToMeasurement, {});
  device(make_frame(mid::kGoToMeasurementAck));
  for (int i = 0; i < 4; ++i)
    device(legacy_frame(static_cast<std::uint16_t>(100 + i), acc_of(i), core::Vec3::Zero(), core::Vec3::Zero()));
  EXPECT_EQ(session.output_mode(), om::kCalibrated);
  EXPECT_EQ(session.output_settings(), os::kTimestampSampleCounter);
  EXPECT_EQ(session.period(), 960);
  ASSERT_EQ(sink.samples.size(), 4u);
  EXPECT_EQ(sink.streams.back().name, "mti-00300543/acc");
  EXPECT_EQ(sink.streams.back().accel.rate_hz, 120.0);
  EXPECT_DOUBLE_EQ(sink.samples[3].t, 3 / 120.0);
}

TEST(XsensSession, LegacyRawModeGivesCountsWithNominalCalibration) {
  SessionOptions options;
  options.hints["output-mode"] = std::to_string(om::kRaw);
  options.hints["output-settings"] = std::to_string(os::kTimestampSampleCounter);
  RecordingSink sink;
  XsensSession session(sink, options);
  Bytes p;
  for (std::uint16_t v : {32768, 32768, 32768 + 6554, 30000, 32768, 32768, 33000, 32000, 31000}) put_u16(p, v);
  put_u16(p, 0x1910);
  put_u16(p, 5);
  session.on_bytes_in(make_frame(mid::kMtData, p), 0);
  ASSERT_EQ(sink.samples.size(), 1u);
  const core::RawSample& s = sink.samples[0];
  EXPECT_EQ(s.acc, core::Vec3(32768, 32768, 32768 + 6554));
  EXPECT_NE(s.flags & core::kAccInCounts, 0u);
  EXPECT_NE(s.flags & core::kGyroInCounts, 0u);
  EXPECT_NE(s.flags & core::kMagInCounts, 0u);
  EXPECT_EQ(s.temperature, 25.0625);
  const core::StreamInfo& info = sink.streams.at(0);
  EXPECT_EQ(info.accel_cal.offset, core::Vec3::Constant(32768));
  // 6554 counts above mid-scale ≈ 1 g with the nominal ±5 g full scale.
  EXPECT_NEAR(6554 / info.accel_cal.sensitivity.z(), core::kStandardGravity, 0.01);
}

TEST(XsensSession, Mtdata2WithOutputConfigurationAck) {
  RecordingSink sink;
  XsensSession session(sink, {});
  Bytes stream = make_frame(mid::kDeviceId, Bytes{0x01, 0x70, 0x01, 0x23});
  append(stream, make_frame(mid::kProductCode, Bytes{'M', 'T', 'i', '-', '1', '0', '0', ' ', ' '}));
  append(stream, make_frame(mid::kFirmwareRev, Bytes{1, 8, 2, 0, 0, 0, 42, 0, 0, 0, 7}));
  append(stream, make_frame(mid::kHardwareVersion, Bytes{2, 1}));
  append(stream, output_configuration_ack(400));
  append(stream, make_frame(mid::kGoToMeasurementAck));
  const std::uint16_t counters[] = {65533, 65534, 65535, 0, 3, 4};
  for (std::uint16_t c : counters) {
    Mtdata2Sample s;
    s.counter = c;
    s.fine = 1000000 + 25u * static_cast<std::uint16_t>(c - 65533);
    s.acc = acc_of(c % 7);
    s.with_mag = (c % 4) == 0;  // magnetometer at 100 Hz: only in every fourth message
    append(stream, mtdata2_frame(s));
  }
  session.on_bytes_in(stream, 5);
  ASSERT_EQ(sink.samples.size(), 6u);
  const core::StreamInfo& info = sink.streams.back();
  EXPECT_EQ(info.name, "mti-01700123/acc");
  EXPECT_EQ(info.accel.rate_hz, 400.0);
  EXPECT_EQ(info.accel.model, "MTi-100 series");
  EXPECT_EQ(info.accel.bandwidth_hz, 200.0);
  EXPECT_EQ(info.firmware, "1.8.2");
  EXPECT_TRUE(info.has_gyro);
  EXPECT_TRUE(info.has_mag);
  EXPECT_EQ(session.device().product, "MTi-100");
  EXPECT_EQ(session.device().hardware, "2.1");
  for (std::size_t i = 0; i < 6; ++i) {
    const std::uint64_t unwrapped = 65533 + static_cast<std::uint16_t>(counters[i] - 65533);
    EXPECT_EQ(sink.samples[i].counter, unwrapped);
    EXPECT_DOUBLE_EQ(sink.samples[i].t, (unwrapped - 65533) * 0.0025);
    EXPECT_EQ((sink.samples[i].flags & core::kMagValid) != 0, counters[i] % 4 == 0) << i;
  }
  EXPECT_EQ(sink.samples[4].lost_before, 2u);
  EXPECT_EQ(session.stats().lost_samples, 2u);
}

TEST(XsensSession, Mtdata2RateInferredFromTimestampsWithoutConfiguration) {
  RecordingSink sink;
  XsensSession session(sink, {});
  Bytes stream;
  for (int i = 0; i < 5; ++i) {
    Mtdata2Sample s;
    s.counter = static_cast<std::uint16_t>(i);
    s.fine = 777 + 100u * i;  // 100 Hz
    append(stream, mtdata2_frame(s));
  }
  session.on_bytes_in(stream, 0);
  ASSERT_EQ(sink.samples.size(), 5u);
  ASSERT_EQ(sink.streams.size(), 1u);  // announced once, with the rate already known
  EXPECT_EQ(sink.streams[0].accel.rate_hz, 100.0);
  EXPECT_DOUBLE_EQ(sink.samples[0].t, 0.0);
  EXPECT_DOUBLE_EQ(sink.samples[4].t, 0.04);
}

TEST(XsensSession, SampleTimeFineWrapsAfterOneDayAndAt2To32) {
  for (std::uint64_t wrap_base : {std::uint64_t{864000000u - 50u}, std::uint64_t{4294967296u - 50u}}) {
    RecordingSink sink;
    XsensSession session(sink, {});
    Bytes stream = output_configuration_ack(400);
    for (int i = 0; i < 5; ++i) {
      Mtdata2Sample s;
      s.counter = static_cast<std::uint16_t>(i);
      const std::uint64_t raw = wrap_base + 25u * i;
      const std::uint64_t modulus = wrap_base < 864000000u ? 864000000u : 4294967296u;
      s.fine = static_cast<std::uint32_t>(raw % modulus);
      append(stream, mtdata2_frame(s));
    }
    session.on_bytes_in(stream, 0);
    ASSERT_EQ(sink.samples.size(), 5u) << wrap_base;
    for (int i = 0; i < 5; ++i) EXPECT_DOUBLE_EQ(sink.samples[i].t, 0.0025 * i) << wrap_base;
    EXPECT_EQ(session.inconsistent_frames(), 0u);
  }
}

TEST(XsensSession, SampleTimeCoarseUnwrapsLongGaps) {
  RecordingSink sink;
  XsensSession session(sink, {});
  Bytes stream = output_configuration_ack(100);
  auto frame = [](std::uint16_t counter, std::uint32_t fine, std::uint32_t coarse) {
    Bytes p, c, f, k;
    put_u16(c, counter);
    put_u32(f, fine);
    put_u32(k, coarse);
    put_packet(p, xdi::kPacketCounter, c);
    put_packet(p, xdi::kSampleTimeFine, f);
    put_packet(p, xdi::kSampleTimeCoarse, k);
    put_vec3_packet(p, xdi::kAcceleration, {0, 0, 9.8});
    return make_frame(mid::kMtData2, p);
  };
  append(stream, frame(0, 863999900, 86399));
  append(stream, frame(1, 0, 86400));  // fine wrapped after one day, coarse did not
  append(stream, frame(2, 100, 86400));
  session.on_bytes_in(stream, 0);
  ASSERT_EQ(sink.samples.size(), 3u);
  EXPECT_DOUBLE_EQ(sink.samples[1].t, 0.01);
  EXPECT_DOUBLE_EQ(sink.samples[2].t, 0.02);
}

TEST(XsensSession, ContradictingCountersAndTimesAreRejected) {
  // A message whose counter and time disagree (a corruption the 8-bit checksum let through) is
  // dropped and counted; the next good one shows the gap.
  RecordingSink sink;
  XsensSession session(sink, {});
  Bytes stream = output_configuration_ack(400);
  auto add = [&](std::uint16_t counter, std::uint32_t fine) {
    Mtdata2Sample s;
    s.counter = counter;
    s.fine = fine;
    append(stream, mtdata2_frame(s));
  };
  add(0, 0);
  add(1, 25);
  add(2 + 256, 50);  // counter high byte corrupted
  add(3, 75);
  add(4, 100 + 4096);  // time corrupted
  add(5, 125);
  session.on_bytes_in(stream, 0);
  ASSERT_EQ(sink.samples.size(), 4u);
  EXPECT_EQ(session.inconsistent_frames(), 2u);
  EXPECT_EQ(sink.samples[2].counter, 3u);
  EXPECT_EQ(sink.samples[2].lost_before, 1u);
  EXPECT_EQ(sink.samples[3].counter, 5u);
  EXPECT_EQ(session.stats().lost_samples, 2u);
  EXPECT_EQ(session.stats().bad_length, 2u);
}

TEST(XsensSession, NonPhysicalValuesAreRejected) {
  // A flipped exponent bit that the checksum missed gives NaN or absurd magnitudes: not data.
  RecordingSink sink;
  XsensSession session(sink, {});
  Bytes stream = output_configuration_ack(100);
  const core::Vec3 values[] = {{0, 0, 9.8}, {0, 0, std::nan("")}, {0, 0, 9.8 * 65536}, {0, 0, 9.8}};
  for (int i = 0; i < 4; ++i) {
    Mtdata2Sample s;
    s.counter = static_cast<std::uint16_t>(i);
    s.fine = 100u * i;
    s.acc = values[i];
    append(stream, mtdata2_frame(s));
  }
  Mtdata2Sample hot;
  hot.counter = 4;
  hot.fine = 400;
  hot.gyro = {0, 1e9, 0};
  append(stream, mtdata2_frame(hot));
  session.on_bytes_in(stream, 0);
  ASSERT_EQ(sink.samples.size(), 2u);
  EXPECT_EQ(sink.samples[1].lost_before, 2u);
  EXPECT_EQ(session.inconsistent_frames(), 3u);
}

TEST(XsensSession, DeviceRestartReanchorsAfterThreeMessages) {
  // The device's clock and counter restart (power cycle without WakeUp seen): after three
  // consistent messages the session follows the new run instead of rejecting it forever.
  RecordingSink sink;
  XsensSession session(sink, {});
  Bytes stream = output_configuration_ack(100);
  for (int i = 0; i < 3; ++i) {
    Mtdata2Sample s;
    s.counter = static_cast<std::uint16_t>(500 + i);
    s.fine = 90000 + 100u * i;
    append(stream, mtdata2_frame(s));
  }
  for (int i = 0; i < 5; ++i) {
    Mtdata2Sample s;
    s.counter = static_cast<std::uint16_t>(i);
    s.fine = 100u * i;
    append(stream, mtdata2_frame(s));
  }
  session.on_bytes_in(stream, 0);
  ASSERT_EQ(sink.samples.size(), 6u);
  EXPECT_EQ(session.inconsistent_frames(), 2u);
  EXPECT_GT(sink.samples[3].t, sink.samples[2].t);
  EXPECT_DOUBLE_EQ(sink.samples[4].t - sink.samples[3].t, 0.01);
}

TEST(XsensSession, StatusWordClippingFlagsTheSample) {
  RecordingSink sink;
  XsensSession session(sink, {});
  Bytes stream = output_configuration_ack(100);
  for (std::uint32_t status : {0x00000003u, 0x00000100u, 0x00080000u, 0x00001800u}) {
    Mtdata2Sample s;
    s.with_counter = false;
    s.with_time = false;
    s.status = status;
    append(stream, mtdata2_frame(s));
  }
  session.on_bytes_in(stream, 0);
  ASSERT_EQ(sink.samples.size(), 4u);
  EXPECT_EQ(sink.samples[0].flags & core::kDeviceClipped, 0u);
  EXPECT_NE(sink.samples[1].flags & core::kDeviceClipped, 0u);  // ClipAccX
  EXPECT_NE(sink.samples[2].flags & core::kDeviceClipped, 0u);  // clipping indication (bit 19)
  EXPECT_EQ(sink.samples[3].flags & core::kDeviceClipped, 0u);  // gyro clip bits only
  EXPECT_DOUBLE_EQ(sink.samples[3].t, 0.03);                    // no timestamps: sample index × period
}

TEST(XsensSession, DeltaVOnlyGivesMeanAcceleration) {
  RecordingSink sink;
  XsensSession session(sink, {});
  const std::vector<OutputEntry> entries = {{xdi::kPacketCounter, 0xFFFF}, {xdi::kDeltaV, 100}};
  Bytes stream = make_frame(mid::kOutputConfigurationAck, serialize_output_configuration(entries));
  Bytes p, c;
  put_u16(c, 1);
  put_packet(p, xdi::kPacketCounter, c);
  put_vec3_packet(p, xdi::kDeltaV, {0.001, 0.002, 0.0981});
  append(stream, make_frame(mid::kMtData2, p));
  session.on_bytes_in(stream, 0);
  ASSERT_EQ(sink.samples.size(), 1u);
  EXPECT_NEAR(sink.samples[0].acc.z(), 9.81, 1e-5);
  EXPECT_NEAR(sink.samples[0].acc.x(), 0.1, 1e-6);
}

TEST(XsensSession, GarbageAndMidFrameStartResync) {
  RecordingSink sink;
  XsensSession session(sink, {});
  Bytes stream = output_configuration_ack(400);
  Bytes data;
  for (int i = 0; i < 6; ++i) {
    Mtdata2Sample s;
    s.counter = static_cast<std::uint16_t>(i);
    s.fine = 25u * i;
    append(data, mtdata2_frame(s));
  }
  // Start in the middle of a frame, and put garbage (with a stray preamble) between two frames.
  const std::size_t frame_size = data.size() / 6;
  Bytes corrupted(data.begin() + 7, data.begin() + 3 * frame_size);
  append(corrupted, Bytes{0xFA, 0x12, 0x34, 0x02, 0xFF});
  corrupted.insert(corrupted.end(), data.begin() + 3 * frame_size, data.end());
  session.on_bytes_in(stream, 0);
  session.on_bytes_in(corrupted, 0);
  ASSERT_EQ(sink.samples.size(), 5u);
  EXPECT_EQ(sink.samples[0].counter, 1u);
  EXPECT_EQ(session.stats().rejected_bytes, frame_size - 7 + 5);
  EXPECT_EQ(session.stats().resyncs, 2u);
}

TEST(XsensSession, ByteByByteEqualsWhole) {
  Bytes stream =
      configuration_frame(kLegacyId, 1152, om::kCalibrated | om::kTemperature, os::kTimestampSampleCounter, 42);
  for (int i = 0; i < 20; ++i) {
    Bytes p;
    write_real(p, 20.0 + i, Precision::kFloat32);
    for (int k = 0; k < 9; ++k) write_real(p, 0.1 * k + i, Precision::kFloat32);
    put_u16(p, static_cast<std::uint16_t>(i * 2));
    append(stream, make_frame(mid::kMtData, p));
    if (i == 7) append(stream, Bytes{0x01, 0xFA, 0xFF});
  }
  RecordingSink whole_sink, split_sink;
  XsensSession whole(whole_sink, {}), split(split_sink, {});
  whole.on_bytes_in(stream, 0);
  for (std::uint8_t b : stream) split.on_bytes_in(Bytes{b}, 0);
  ASSERT_EQ(whole_sink.samples.size(), 20u);
  ASSERT_EQ(split_sink.samples.size(), 20u);
  for (std::size_t i = 0; i < 20; ++i) {
    EXPECT_EQ(whole_sink.samples[i].acc, split_sink.samples[i].acc);
    EXPECT_EQ(whole_sink.samples[i].t, split_sink.samples[i].t);
    EXPECT_EQ(whole_sink.samples[i].temperature, 20.0 + double(i));
    EXPECT_EQ(whole_sink.samples[i].lost_before, i == 0 ? 0u : 1u);
  }
  EXPECT_EQ(whole.stats().rejected_bytes, split.stats().rejected_bytes);
  EXPECT_EQ(whole.stats().lost_samples, 19u);
}

TEST(XsensSession, DeviceErrorsAreReportedByName) {
  RecordingSink sink;
  XsensSession session(sink, {});
  Bytes stream = make_frame(mid::kError, Bytes{0x03});
  append(stream, make_frame(mid::kError, Bytes{0x04}));
  append(stream, make_frame(0x7B, Bytes{1, 2}));  // not in the table
  session.on_bytes_in(stream, 0);
  ASSERT_EQ(sink.messages.size(), 2u);
  EXPECT_EQ(sink.messages[0], "Error 0x03 (invalid period)");
  EXPECT_EQ(sink.messages[1], "Error 0x04 (invalid / unimplemented message)");
  EXPECT_EQ(session.stats().device_errors, 2u);
  EXPECT_EQ(session.stats().unknown, 1u);
}

TEST(XsensSession, Mk4FirmwareFromConfigurationTail) {
  RecordingSink sink;
  XsensSession session(sink, {});
  Configuration c;
  c.device_id = c.master_id = 0x037003F8;
  c.output_settings = 1;
  c.tail = {0x00, 0x27, 0x01, 0x08, 0x02, 0x49, 0x05, 0x01};  // real MTi-300 reply (xbus.md §2)
  session.on_bytes_in(make_frame(mid::kConfiguration, c.serialize()), 0);
  EXPECT_EQ(session.device().id, "mti-037003F8");
  EXPECT_EQ(session.device().firmware, "1.8.2");
  ASSERT_TRUE(session.configuration().has_value());
  EXPECT_EQ(session.configuration()->period, 1152);
}

}  // namespace
}  // namespace gaitd::drivers::xsens
