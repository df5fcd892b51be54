#pragma once
// Legacy MTData (MID 0x32) of the MTi/MTx/MTi-G Mk1–3 (xbus.md §4). The payload is not
// self-describing: its layout follows from OutputMode and OutputSettings, in the order of the CMT
// library's Packet::getDataSize for a stand-alone MTi (sample counter at the end).
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/expected.hpp"
#include "core/types.hpp"
#include "drivers/xsens_mti/mtdata2.hpp"

namespace gaitd::drivers::xsens {

namespace output_mode {  // xbus.md §4 OutputMode bits
inline constexpr std::uint16_t kTemperature = 0x0001;
inline constexpr std::uint16_t kCalibrated = 0x0002;
inline constexpr std::uint16_t kOrientation = 0x0004;
inline constexpr std::uint16_t kAuxiliary = 0x0008;
inline constexpr std::uint16_t kPosition = 0x0010;
inline constexpr std::uint16_t kVelocity = 0x0020;
inline constexpr std::uint16_t kStatus = 0x0800;
inline constexpr std::uint16_t kRawGps = 0x1000;
inline constexpr std::uint16_t kRaw = 0x4000;
inline constexpr std::uint16_t kKnownBits = 0x583F;
}  // namespace output_mode

namespace output_settings {  // xbus.md §4 OutputSettings bits
inline constexpr std::uint32_t kTimestampMask = 0x00000003;
inline constexpr std::uint32_t kTimestampNone = 0x0;
inline constexpr std::uint32_t kTimestampSampleCounter = 0x1;
inline constexpr std::uint32_t kOrientationMask = 0x0000000C;
inline constexpr std::uint32_t kOrientationQuaternion = 0x0;
inline constexpr std::uint32_t kOrientationEuler = 0x4;
inline constexpr std::uint32_t kOrientationMatrix = 0x8;
inline constexpr std::uint32_t kNoAcc = 0x10;
inline constexpr std::uint32_t kNoGyr = 0x20;
inline constexpr std::uint32_t kNoMag = 0x40;
inline constexpr std::uint32_t kDataFormatMask = 0x00000300;
inline constexpr std::uint32_t kNoAin1 = 0x400;
inline constexpr std::uint32_t kNoAin2 = 0x800;
inline constexpr std::uint32_t kNed = 0x80000000;
}  // namespace output_settings

// Byte offsets of each item inside one MTData payload; -1 = absent.
struct LegacyLayout {
  std::uint16_t mode = 0;
  std::uint32_t settings = 0;
  Precision precision = Precision::kFloat32;
  std::size_t length = 0;  // exact payload length
  int raw = -1;            // 20 B: acc, gyr, mag (u16 each), temperature (i16, 1/256 °C)
  int temperature = -1;
  int acc = -1;
  int gyr = -1;
  int mag = -1;
  int orientation = -1;
  int orientation_values = 0;  // 4 quaternion, 3 Euler, 9 matrix
  int status = -1;
  int counter = -1;
};

// The layout for one (mode, settings) pair, or kUnsupported naming the reason: unknown mode bits,
// orientation code 11, or a timestamp other than none / sample counter (ETHZ's "UTC" 0x2 is
// unverified, xbus.md §4).
Expected<LegacyLayout> legacy_layout(std::uint16_t mode, std::uint32_t settings);

enum LegacyField : std::uint32_t {
  kLegacyRaw = 1u << 0,
  kLegacyTemperature = 1u << 1,
  kLegacyAcc = 1u << 2,
  kLegacyGyr = 1u << 3,
  kLegacyMag = 1u << 4,
  kLegacyStatus = 1u << 5,
  kLegacyCounter = 1u << 6,
};

struct LegacyData {
  std::uint32_t fields = 0;
  core::Vec3 raw_acc = core::Vec3::Zero();  // unsigned 16-bit ADC counts
  core::Vec3 raw_gyr = core::Vec3::Zero();
  core::Vec3 raw_mag = core::Vec3::Zero();
  double temperature = 0.0;             // °C (calibrated item, or raw temperature / 256)
  core::Vec3 acc = core::Vec3::Zero();  // m/s²
  core::Vec3 gyr = core::Vec3::Zero();  // rad/s
  core::Vec3 mag = core::Vec3::Zero();  // a.u.
  std::uint8_t status = 0;
  std::uint16_t counter = 0;
};

// False if the payload length differs from layout.length (nothing is read then).
bool parse_mtdata(std::span<const std::uint8_t> payload, const LegacyLayout& layout, LegacyData& out);

}  // namespace gaitd::drivers::xsens
