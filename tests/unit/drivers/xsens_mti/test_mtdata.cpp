// Legacy MTData layouts and parsing (xbus.md §4): the 18 / 14 / 36-byte examples, raw ADC words,
// signed raw temperature, sample counter at the end, precisions, unsupported settings.
#include <bit>
#include <gtest/gtest.h>
#include <vector>

#include "drivers/xsens_mti/mtdata.hpp"
#include "drivers/xsens_mti/xbus.hpp"

namespace gaitd::drivers::xsens {
namespace {

using Bytes = std::vector<std::uint8_t>;
namespace om = output_mode;
namespace os = output_settings;

std::size_t length_of(std::uint16_t mode, std::uint32_t settings) {
  auto layout = legacy_layout(mode, settings);
  EXPECT_TRUE(layout.has_value()) << layout.error().message;
  return layout ? layout->length : 0;
}

TEST(LegacyLayout, ExamplesOfTheReference) {
  // xbus.md §4: CMT defaults (quaternion + sample counter) → 18 bytes (`FA FF 32 12`).
  EXPECT_EQ(length_of(om::kOrientation, os::kTimestampSampleCounter), 18u);
  // Euler + counter → 14 (`FA FF 32 0E`).
  EXPECT_EQ(length_of(om::kOrientation, os::kOrientationEuler | os::kTimestampSampleCounter), 14u);
  // Calibrated acc + gyr (no mag) + Euler, no counter → 36.
  EXPECT_EQ(length_of(om::kCalibrated | om::kOrientation, os::kOrientationEuler | os::kNoMag), 36u);
  // What our driver configures: calibrated acc/gyr/mag + counter, float → 38.
  EXPECT_EQ(length_of(om::kCalibrated, os::kTimestampSampleCounter), 38u);
  // Raw ADC + counter → 22; matrix orientation in fp16.32 → 54 (+2).
  EXPECT_EQ(length_of(om::kRaw, os::kTimestampSampleCounter), 22u);
  EXPECT_EQ(length_of(om::kOrientation, os::kOrientationMatrix | 0x200 | os::kTimestampSampleCounter), 56u);
  // Temperature + calibrated in double, status byte → 8 + 72 + 1.
  EXPECT_EQ(length_of(om::kTemperature | om::kCalibrated | om::kStatus, 0x300), 81u);
  // MTi-G items: raw GPS 44, aux 2+2, position and velocity 3 values each.
  EXPECT_EQ(length_of(om::kRawGps | om::kAuxiliary | om::kPosition | om::kVelocity, 0), 44u + 4 + 12 + 12);
  EXPECT_EQ(length_of(om::kAuxiliary, os::kNoAin2), 2u);
}

TEST(LegacyLayout, UnsupportedSettingsAreNamed) {
  auto bad_mode = legacy_layout(0x0100, 0);
  ASSERT_FALSE(bad_mode.has_value());
  EXPECT_EQ(bad_mode.error().code, Errc::kUnsupported);
  EXPECT_NE(bad_mode.error().message.find("0x0100"), std::string::npos);
  EXPECT_FALSE(legacy_layout(om::kOrientation, 0xC).has_value());  // orientation code 11
  EXPECT_FALSE(legacy_layout(om::kCalibrated, 0x2).has_value());   // "UTC" timestamp: unverified
}

TEST(LegacyParse, CalibratedFloatsAndCounterAtTheEnd) {
  auto layout = legacy_layout(om::kTemperature | om::kCalibrated, os::kTimestampSampleCounter);
  ASSERT_TRUE(layout.has_value());
  Bytes p;
  const Bytes g = {0x41, 0x1C, 0xF5, 0xC3};  // 9.81f
  put_u32(p, std::bit_cast<std::uint32_t>(21.5f));
  for (float v : {0.5f, -0.25f}) put_u32(p, std::bit_cast<std::uint32_t>(v));
  p.insert(p.end(), g.begin(), g.end());
  for (float v : {0.01f, 0.02f, -0.03f, 0.4f, 0.0f, -0.9f}) put_u32(p, std::bit_cast<std::uint32_t>(v));
  put_u16(p, 0xFFFE);
  ASSERT_EQ(p.size(), layout->length);
  LegacyData d;
  ASSERT_TRUE(parse_mtdata(p, *layout, d));
  EXPECT_EQ(d.fields, kLegacyTemperature | kLegacyAcc | kLegacyGyr | kLegacyMag | kLegacyCounter);
  EXPECT_EQ(d.temperature, 21.5);
  EXPECT_EQ(d.acc, core::Vec3(0.5, -0.25, double(9.81f)));
  EXPECT_EQ(d.gyr, core::Vec3(double(0.01f), double(0.02f), double(-0.03f)));
  EXPECT_EQ(d.mag, core::Vec3(double(0.4f), 0.0, double(-0.9f)));
  EXPECT_EQ(d.counter, 0xFFFE);
  p.push_back(0);
  EXPECT_FALSE(parse_mtdata(p, *layout, d));  // one byte too many
}

TEST(LegacyParse, RawAdcWordsAndSignedTemperature) {
  auto layout = legacy_layout(om::kRaw | om::kStatus, os::kTimestampSampleCounter);
  ASSERT_TRUE(layout.has_value());
  ASSERT_EQ(layout->length, 23u);
  Bytes p;
  for (std::uint16_t v : {32768, 32000, 40000, 100, 65535, 0, 1, 2, 3}) put_u16(p, v);
  put_u16(p, 0xFE70);  // −400/256 = −1.5625 °C (two's complement, xbus.md §4)
  p.push_back(0x07);
  put_u16(p, 42);
  LegacyData d;
  ASSERT_TRUE(parse_mtdata(p, *layout, d));
  EXPECT_EQ(d.raw_acc, core::Vec3(32768, 32000, 40000));
  EXPECT_EQ(d.raw_gyr, core::Vec3(100, 65535, 0));
  EXPECT_EQ(d.raw_mag, core::Vec3(1, 2, 3));
  EXPECT_EQ(d.temperature, -1.5625);
  EXPECT_EQ(d.status, 7);
  EXPECT_EQ(d.counter, 42);
  // 0x1910 = +25.0625 °C ([MT0100P] p.19).
  p[18] = 0x19, p[19] = 0x10;
  ASSERT_TRUE(parse_mtdata(p, *layout, d));
  EXPECT_EQ(d.temperature, 25.0625);
}

TEST(LegacyParse, OrientationIsSkippedBySizeInFixedPoint) {
  // fp12.20 (settings bits 9..8 = 01): acc, then a quaternion (4 values) we skip, then the counter.
  auto layout =
      legacy_layout(om::kCalibrated | om::kOrientation, 0x100 | os::kNoGyr | os::kNoMag | os::kTimestampSampleCounter);
  ASSERT_TRUE(layout.has_value());
  ASSERT_EQ(layout->length, 12u + 16 + 2);
  Bytes p;
  put_u32(p, 0x009CF5C3);  // ≈ 9.81
  put_u32(p, 0xFFE80000);  // −1.5
  put_u32(p, 0x00100000);  // 1.0
  p.insert(p.end(), 16, 0xEE);
  put_u16(p, 9);
  LegacyData d;
  ASSERT_TRUE(parse_mtdata(p, *layout, d));
  EXPECT_NEAR(d.acc.x(), 9.81, 1e-6);
  EXPECT_EQ(d.acc.y(), -1.5);
  EXPECT_EQ(d.acc.z(), 1.0);
  EXPECT_EQ(d.counter, 9);
  EXPECT_EQ(d.fields, kLegacyAcc | kLegacyCounter);
}

}  // namespace
}  // namespace gaitd::drivers::xsens
