#pragma once
// Intrinsic calibration: raw units → SI, C = R⁻¹·K⁻¹·(u − b) (METHODS.md, shimmer3.md §5.1).
#include "core/expected.hpp"
#include "core/sensor.hpp"

namespace gaitd::core {

class IntrinsicCalibrator {
 public:
  // Fails (kInvalidArgument) if a sensitivity is zero or not finite, or R is singular.
  static Expected<IntrinsicCalibrator> create(const IntrinsicCalibration& calibration);
  Vec3 operator()(const Vec3& raw) const { return matrix_ * (raw - offset_); }
  // The inverse map (SI → raw units), used by emulators to produce counts.
  Vec3 to_raw(const Vec3& si) const { return inverse_ * si + offset_; }

 private:
  Mat3 matrix_ = Mat3::Identity();   // R⁻¹K⁻¹, precomputed
  Mat3 inverse_ = Mat3::Identity();  // K·R
  Vec3 offset_ = Vec3::Zero();
};

}  // namespace gaitd::core
