// Intrinsic calibration C = R⁻¹·K⁻¹·(u − b) (shimmer3.md §5.1) and its inverse.
#include <Eigen/LU>
#include <cmath>
#include <gtest/gtest.h>
#include <limits>

#include "core/calibration/intrinsic.hpp"

namespace gaitd::core {
namespace {

IntrinsicCalibration shimmer_ln_defaults() {
  // KXRB5-2042 defaults (shimmer3.md §5.3).
  IntrinsicCalibration c;
  c.offset = Vec3::Constant(2047);
  c.sensitivity = Vec3::Constant(83);
  c.alignment << 0, -1, 0, -1, 0, 0, 0, 0, -1;
  return c;
}

TEST(IntrinsicCalibrator, AppliesTheFerrarisFormula) {
  IntrinsicCalibration c;
  c.offset = Vec3(2000, 2100, 1900);
  c.sensitivity = Vec3(80, 85, 90);
  c.alignment << 0.99, 0.02, -0.01, -0.03, 1.0, 0.02, 0.01, -0.02, 0.98;
  auto cal = IntrinsicCalibrator::create(c);
  ASSERT_TRUE(cal);
  const Vec3 u(2500, 1500, 3000);
  const Vec3 expected = c.alignment.inverse() * Mat3(c.sensitivity.asDiagonal()).inverse() * (u - c.offset);
  EXPECT_LT(((*cal)(u)-expected).norm(), 1e-12);
  EXPECT_LT((cal->to_raw((*cal)(u)) - u).norm(), 1e-9);
  const Vec3 si(1.0, -9.8, 3.0);
  EXPECT_LT(((*cal)(cal->to_raw(si)) - si).norm(), 1e-12);
}

TEST(IntrinsicCalibrator, ShimmerDefaultsReadGravity) {
  auto cal = IntrinsicCalibrator::create(shimmer_ln_defaults());
  ASSERT_TRUE(cal);
  // Device z down (alignment row 3 = −z): 1 g up on the output z axis is 2047 − 83·g counts raw.
  const Vec3 raw(2047, 2047, 2047 - 83 * kStandardGravity);
  EXPECT_LT(((*cal)(raw)-Vec3(0, 0, kStandardGravity)).norm(), 1e-12);
  EXPECT_EQ((*cal)(Vec3::Constant(2047)), Vec3::Zero());
}

TEST(IntrinsicCalibrator, IdentityIsSi) {
  auto cal = IntrinsicCalibrator::create(IntrinsicCalibration::identity());
  ASSERT_TRUE(cal);
  const Vec3 v(0.5, -2.0, 9.81);
  EXPECT_EQ((*cal)(v), v);
  EXPECT_EQ(cal->to_raw(v), v);
}

TEST(IntrinsicCalibrator, RejectsUnusableCalibrations) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<IntrinsicCalibration> bad;
  for (double k : {0.0, nan, inf, -inf}) {
    IntrinsicCalibration c = shimmer_ln_defaults();
    c.sensitivity[1] = k;
    bad.push_back(c);
  }
  IntrinsicCalibration offset = shimmer_ln_defaults();
  offset.offset[2] = nan;
  bad.push_back(offset);
  IntrinsicCalibration zero = shimmer_ln_defaults();
  zero.alignment = Mat3::Zero();  // an all-zero calibration block
  bad.push_back(zero);
  IntrinsicCalibration rank2 = shimmer_ln_defaults();
  rank2.alignment << 1, 0, 0, 0, 1, 0, 1, 1, 0;  // third row in the span of the first two
  bad.push_back(rank2);
  IntrinsicCalibration nan_r = shimmer_ln_defaults();
  nan_r.alignment(1, 1) = nan;
  bad.push_back(nan_r);
  for (const auto& c : bad) {
    auto cal = IntrinsicCalibrator::create(c);
    ASSERT_FALSE(cal);
    EXPECT_EQ(cal.error().code, Errc::kInvalidArgument);
    EXPECT_NE(cal.error().message.find("intrinsic calibration"), std::string::npos);
  }
  // Negative sensitivities and mirrored alignments are legitimate (device axes point anywhere).
  IntrinsicCalibration mirrored = shimmer_ln_defaults();
  mirrored.sensitivity = Vec3(-83, 83, 83);
  EXPECT_TRUE(IntrinsicCalibrator::create(mirrored));
}

}  // namespace
}  // namespace gaitd::core
