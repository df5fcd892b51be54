#pragma once
// What the pipeline publishes. Plain data, no heap: results travel through lock-free rings to the
// server and are turned into protocol objects (proto/messages) there.
#include <array>
#include <cstdint>

#include "core/config.hpp"
#include "core/estimate/method.hpp"
#include "core/timing/host_time.hpp"
#include "core/types.hpp"

namespace gaitd::core {

enum QualityFlag : std::uint32_t {
  kQualityGap = 1u << 0,           // samples lost inside the segment
  kQualitySaturated = 1u << 1,     // a sample within saturation_fraction of the range
  kQualityUncalibrated = 1u << 2,  // no orientation calibration (or defaults only)
  kQualityTooLong = 1u << 3,       // closed at max_segment_s (gait: max_stride_s)
  kQualityNotAtRest = 1u << 4,     // start or end window not at rest
  kQualityBandwidth = 1u << 5,     // motion content beyond the sensor's bandwidth
  kQualityNotClosed = 1u << 6,     // OFI calibration velocity did not close
  kQualityDeviceLost = 1u << 7,    // the device was lost while the segment was open
  kQualityAttitudeDrift = 1u << 8,   // gyro path: the end-rest attitude correction exceeded drift_limit_deg
  kQualityRotated = 1u << 9,         // accelerometer only: the two rests are tilted apart (gravity leaked)
  kQualityNoGyro = 1u << 10,         // the attitude could not be followed: gyro missing (gait mode) or lost
  kQualityGyroSaturated = 1u << 11,  // a rate within gyro_saturation_fraction of the gyro's range
  kQualityStartUnseen = 1u << 12,    // the stream was not seen coming to rest before the segment
  kQualityMagDisturbed = 1u << 13,   // the magnetometer was not trusted: heading carried, not measured
  kQualityImpactClipped = 1u << 14,  // gait: only heel-strike-short clipped runs (gait.max_clip_s); informative
};
inline constexpr std::array<const char*, 15> kQualityFlagNames = {
    "gap",         "saturated",      "uncalibrated", "too_long", "not_at_rest",    "bandwidth",
    "not_closed",  "device_lost",    "attitude_drift", "rotated", "no_gyro",       "gyro_saturated",
    "start_unseen", "mag_disturbed", "impact_clipped"};
// Flags that make a distance untrustworthy (valid:false).
inline constexpr std::uint32_t kInvalidatingFlags = kQualityGap | kQualitySaturated | kQualityTooLong |
                                                    kQualityNotAtRest | kQualityDeviceLost | kQualityAttitudeDrift |
                                                    kQualityRotated | kQualityNoGyro | kQualityGyroSaturated |
                                                    kQualityStartUnseen;

struct MethodEstimate {
  Method method = Method::kCms;
  bool present = false;     // method computed for this segment
  bool finite = true;       // false: the numbers were not finite and must not be published
  double distance = 0.0;    // m, component along the configured axis
  Vec3 vector = Vec3::Zero();  // m, global frame
  double noise = 0.0;       // m, predicted 1-σ error from sensor noise (along the axis)
  Vec3 noise_axes = Vec3::Zero();  // m, the same per global axis (x, y, z)
  double ofi_fc = 0.0;      // Hz (OFI only)
  bool ofi_blended = false; // OFI: direct/reverse blend used on the axis
  bool operator==(const MethodEstimate&) const = default;
};

// Gait mode: the stride a segment is (HUMAN_MOTION.md §5), from the primary method's displacement.
struct StrideResult {
  bool present = false;
  double length = 0.0;     // m, horizontal norm of the displacement
  double time = 0.0;       // s, mid-stance to mid-stance
  double turn = 0.0;       // rad, heading change (counter-clockwise seen from above positive)
  double vertical = 0.0;   // m, vertical displacement
  double clearance = 0.0;  // m, the highest point above the start during the stride
  double speed = 0.0;      // m/s, length / time
  std::uint32_t bout = 0;    // 1-based per stream
  std::uint32_t number = 0;  // 1-based within the bout
  bool operator==(const StrideResult&) const = default;
};

struct SegmentResult {
  StreamId stream = 0;
  std::uint32_t segment = 0;   // 1-based per stream
  double t_start = 0.0;        // s, device clock since stream start
  double t_end = 0.0;
  double duration = 0.0;       // (samples − 1)/fs
  std::uint32_t samples = 0;
  Axis axis = Axis::kZ;
  std::array<MethodEstimate, kMethodCount> estimates{};  // indexed by Method
  Method primary = Method::kMsi;
  std::uint32_t quality = 0;   // QualityFlag bits
  bool valid = true;
  std::uint32_t lost_samples = 0;
  double peak_acc = 0.0;       // m/s², max of the axis motion acceleration
  double min_acc = 0.0;        // m/s², min of the axis motion acceleration
  // Attitude (HUMAN_MOTION.md §3): tracked through the segment by the gyro, or fixed (accelerometer only).
  bool attitude_tracked = false;
  double turn = 0.0;                 // rad, heading change of the sensor over the segment (tracked only)
  double attitude_correction = 0.0;  // rad, |δ|, the end-rest correction spread over the segment
  Vec3 travel = Vec3::UnitX();       // unit horizontal direction of the primary's displacement (Axis::kTravel)
  StrideResult stride;
  HostTime host_start;         // t_start and t_end on the host clock (core/timing/clock_map.hpp)
  HostTime host_end;
  bool operator==(const SegmentResult&) const = default;  // exactly (NaN ≠ NaN)
};

// Gait mode: a bout of walking ended (standing longer than gait.bout_gap_s, or the device was lost).
struct BoutResult {
  StreamId stream = 0;
  std::uint32_t bout = 0;       // 1-based per stream
  std::uint32_t strides = 0;    // strides published (valid or not)
  std::uint32_t valid_strides = 0;
  double t_start = 0.0;         // s, start of the first stride
  double t_end = 0.0;           // s, end of the last stride
  double distance = 0.0;        // m, sum of the valid strides' lengths
  double cadence = 0.0;         // steps/min: 120·strides/(t_end − t_start), every stride over the bout's span
  double stride_length = 0.0;   // m, mean over the valid strides
  double stride_time = 0.0;     // s, mean over the valid strides
  double speed = 0.0;           // m/s, distance / time of the valid strides
  HostTime host_start;          // t_start and t_end on the host clock
  HostTime host_end;
  bool operator==(const BoutResult&) const = default;
};

// The component of a global-frame vector along a result's axis (x, y, z, or its travel direction).
inline double along_axis(Axis axis, const Vec3& travel, const Vec3& v) {
  switch (axis) {
    case Axis::kX:
      return v.x();
    case Axis::kY:
      return v.y();
    case Axis::kZ:
      return v.z();
    case Axis::kTravel:
      return travel.x() * v.x() + travel.y() * v.y();
  }
  return v.z();
}

enum class CalibrationKind : std::uint8_t { kOrientation, kOfi };

struct CalibrationResult {
  StreamId stream = 0;
  CalibrationKind kind = CalibrationKind::kOrientation;
  double t = 0.0;              // device time at the end of the window
  bool ok = false;
  bool used_magnetometer = false;
  Mat3 rotation = Mat3::Identity();  // sensor → global
  double gravity = 0.0;        // |mg|, m/s²
  Vec3 sigma = Vec3::Zero();   // measured rest noise per sensor axis, m/s²
  Vec3 phi = Vec3::Zero();     // measured lag-1 correlation per sensor axis
  double ofi_fc = 0.0;         // Hz (kOfi)
  bool ofi_closed = true;      // false: flagged not_closed
  std::uint32_t error = 0;     // 0 ok; else an Errc value (not at rest, …)
};

enum class SegmentState : std::uint8_t { kOpened, kClosed, kDiscarded };

struct SegmentEventInfo {
  StreamId stream = 0;
  std::uint32_t segment = 0;
  SegmentState state = SegmentState::kOpened;
  double t = 0.0;  // t_start for kOpened, t_end for kClosed
  HostTime host;   // t on the host clock
};

}  // namespace gaitd::core
