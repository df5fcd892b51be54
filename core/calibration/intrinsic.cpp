#include "core/calibration/intrinsic.hpp"

#include <Eigen/LU>
#include <cmath>
#include <string>

namespace gaitd::core {
namespace {

std::string axis_name(int i) {
  return std::string(1, static_cast<char>('x' + i));
}

}  // namespace

Expected<IntrinsicCalibrator> IntrinsicCalibrator::create(const IntrinsicCalibration& calibration) {
  for (int i = 0; i < 3; ++i) {
    const double k = calibration.sensitivity[i];
    if (!std::isfinite(k) || k == 0.0) {
      return make_error(Errc::kInvalidArgument, "intrinsic calibration: sensitivity " + axis_name(i) + " = " +
                                                    std::to_string(k) + " (must be finite and non-zero)");
    }
    if (!std::isfinite(calibration.offset[i]))
      return make_error(Errc::kInvalidArgument, "intrinsic calibration: offset " + axis_name(i) + " is not finite");
  }
  const Mat3& r = calibration.alignment;
  if (!r.allFinite()) return make_error(Errc::kInvalidArgument, "intrinsic calibration: alignment is not finite");
  // Singular relative to the matrix's own scale: device alignment matrices are stored as int8/100
  // (shimmer3.md §5.2), so their entries are O(1) but an all-zero or rank-deficient one is a bad block.
  const double scale = r.norm();
  const double det = r.determinant();
  if (scale == 0.0 || std::abs(det) <= 1e-9 * scale * scale * scale) {
    return make_error(Errc::kInvalidArgument,
                      "intrinsic calibration: alignment matrix is singular (det " + std::to_string(det) + ")");
  }
  IntrinsicCalibrator c;
  const Mat3 k = calibration.sensitivity.asDiagonal();
  // C = R⁻¹·K⁻¹·(u − b) (shimmer3.md §5.1), precomputed as one matrix.
  c.matrix_ = r.inverse() * k.inverse();
  c.inverse_ = k * r;
  c.offset_ = calibration.offset;
  return c;
}

}  // namespace gaitd::core
