#include "drivers/xsens_mti/mtdata.hpp"

#include <cstdio>

#include "drivers/xsens_mti/xbus.hpp"

namespace gaitd::drivers::xsens {

Expected<LegacyLayout> legacy_layout(std::uint16_t mode, std::uint32_t settings) {
  char why[160];
  if ((mode & ~output_mode::kKnownBits) != 0) {
    std::snprintf(why, sizeof why, "legacy output mode 0x%04X has bits outside the MTi/MTi-G table (xbus.md §4)", mode);
    return make_error(Errc::kUnsupported, why);
  }
  const std::uint32_t timestamp = settings & output_settings::kTimestampMask;
  if (timestamp != output_settings::kTimestampNone && timestamp != output_settings::kTimestampSampleCounter) {
    std::snprintf(why, sizeof why,
                  "legacy output settings 0x%08X: timestamp code %u is not supported (only none and sample counter)",
                  settings, timestamp);
    return make_error(Errc::kUnsupported, why);
  }
  LegacyLayout l;
  l.mode = mode;
  l.settings = settings;
  l.precision = static_cast<Precision>((settings & output_settings::kDataFormatMask) >> 8);
  const int v = static_cast<int>(value_size(l.precision));
  int off = 0;
  // Order of CMT Packet::getDataSize for a stand-alone MTi (xbus.md §4 "Payload order").
  if (mode & output_mode::kRaw) l.raw = off, off += 20;
  if (mode & output_mode::kRawGps) off += 44;
  if (mode & output_mode::kTemperature) l.temperature = off, off += v;
  if (mode & output_mode::kCalibrated) {
    if (!(settings & output_settings::kNoAcc)) l.acc = off, off += 3 * v;
    if (!(settings & output_settings::kNoGyr)) l.gyr = off, off += 3 * v;
    if (!(settings & output_settings::kNoMag)) l.mag = off, off += 3 * v;
  }
  if (mode & output_mode::kOrientation) {
    switch (settings & output_settings::kOrientationMask) {
      case output_settings::kOrientationQuaternion:
        l.orientation_values = 4;
        break;
      case output_settings::kOrientationEuler:
        l.orientation_values = 3;
        break;
      case output_settings::kOrientationMatrix:
        l.orientation_values = 9;
        break;
      default:
        std::snprintf(why, sizeof why, "legacy output settings 0x%08X: orientation code 3 is undefined", settings);
        return make_error(Errc::kUnsupported, why);
    }
    l.orientation = off, off += l.orientation_values * v;
  }
  if (mode & output_mode::kAuxiliary) {
    if (!(settings & output_settings::kNoAin1)) off += 2;
    if (!(settings & output_settings::kNoAin2)) off += 2;
  }
  if (mode & output_mode::kPosition) off += 3 * v;
  if (mode & output_mode::kVelocity) off += 3 * v;
  if (mode & output_mode::kStatus) l.status = off, off += 1;
  if (timestamp == output_settings::kTimestampSampleCounter) l.counter = off, off += 2;
  l.length = static_cast<std::size_t>(off);
  return l;
}

namespace {
core::Vec3 read_vec(const std::uint8_t* p, Precision precision) {
  const std::size_t n = value_size(precision);
  return {read_real(p, precision), read_real(p + n, precision), read_real(p + 2 * n, precision)};
}
core::Vec3 read_u16x3(const std::uint8_t* p) {
  return {double(load_u16(p)), double(load_u16(p + 2)), double(load_u16(p + 4))};
}
}  // namespace

bool parse_mtdata(std::span<const std::uint8_t> payload, const LegacyLayout& layout, LegacyData& out) {
  if (payload.size() != layout.length) return false;
  const std::uint8_t* p = payload.data();
  out.fields = 0;
  if (layout.raw >= 0) {
    const std::uint8_t* r = p + layout.raw;
    out.raw_acc = read_u16x3(r);
    out.raw_gyr = read_u16x3(r + 6);
    out.raw_mag = read_u16x3(r + 12);
    // xbus.md §4: the raw temperature is two's complement in 1/256 °C (ETHZ's unsigned reading is wrong below 0 °C).
    out.temperature = static_cast<double>(static_cast<std::int16_t>(load_u16(r + 18))) / 256.0;
    out.fields |= kLegacyRaw | kLegacyTemperature;
  }
  if (layout.temperature >= 0) {
    out.temperature = read_real(p + layout.temperature, layout.precision);
    out.fields |= kLegacyTemperature;
  }
  if (layout.acc >= 0) out.acc = read_vec(p + layout.acc, layout.precision), out.fields |= kLegacyAcc;
  if (layout.gyr >= 0) out.gyr = read_vec(p + layout.gyr, layout.precision), out.fields |= kLegacyGyr;
  if (layout.mag >= 0) out.mag = read_vec(p + layout.mag, layout.precision), out.fields |= kLegacyMag;
  if (layout.status >= 0) out.status = p[layout.status], out.fields |= kLegacyStatus;
  if (layout.counter >= 0) out.counter = load_u16(p + layout.counter), out.fields |= kLegacyCounter;
  return true;
}

}  // namespace gaitd::drivers::xsens
