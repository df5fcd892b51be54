// restore_clipped_velocity (docs/METHODS.md "Clipped impacts") on analytic strides: a pulse whose
// velocity returns to zero, a bias the rest windows see, and a deficit at the clipped samples.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "core/estimate/estimators.hpp"
#include "core/estimate/impact.hpp"

namespace gaitd::core {
namespace {

constexpr double kFs = 400.0;
constexpr std::size_t kN = 401, kRest = 40;

// One sine period of acceleration between two 0.1 s rests (zero net velocity), plus a bias.
std::vector<Vec3> stride(const Vec3& bias) {
  std::vector<Vec3> a(kN, bias);
  for (std::size_t k = kRest; k < kN - kRest; ++k) {
    const double u = static_cast<double>(k - kRest) / static_cast<double>(kN - 2 * kRest - 1);
    a[k] += Vec3(3.0, 0.0, 8.0) * std::sin(2.0 * std::numbers::pi * u);
  }
  return a;
}

// The end velocity beyond a constant drift (the bias, which both rest windows see).
Vec3 end_velocity(const std::vector<Vec3>& a, const Vec3& drift) {
  Vec3 v = Vec3::Zero();
  for (std::size_t k = 1; k < a.size(); ++k) v += 0.5 / kFs * (a[k - 1] + a[k] - 2.0 * drift);
  return v;
}

TEST(ClippedImpact, TheDeficitAtTheClippedSamplesIsPutBackExactly) {
  const Vec3 bias(0.02, -0.01, 0.03);
  const std::vector<Vec3> truth = stride(bias);
  std::vector<Vec3> a = truth;
  std::vector<std::uint8_t> clipped(kN, 0);
  const Vec3 deficit(0.0, 0.0, -40.0);  // m/s² lost at each of 6 samples: 0.6 m/s
  for (std::size_t k = 300; k < 306; ++k) {
    a[k] += deficit;
    clipped[k] = 1;
  }
  const Vec3 restored = restore_clipped_velocity(a, clipped, kFs, kRest, RestContext{});
  EXPECT_NEAR(restored.z(), 6 * 40.0 / kFs, 1e-9);
  for (std::size_t k = 0; k < kN; ++k) EXPECT_LT((a[k] - truth[k]).norm(), 1e-9) << k;
  EXPECT_LT(end_velocity(a, bias).norm(), 1e-12);
  // MSI on the repaired samples is MSI on the truth.
  EstimatorWorkspace ws(kN);
  EstimatorParams p;
  p.fs = kFs;
  p.rest_window = kRest;
  const auto repaired = estimate(Method::kMsi, a, p, ws);
  const auto original = estimate(Method::kMsi, truth, p, ws);
  ASSERT_TRUE(repaired && original);
  EXPECT_LT((repaired->displacement - original->displacement).norm(), 1e-9);
}

TEST(ClippedImpact, TheRestContextEntersTheDriftAsDdiTakesIt) {
  // A bias seen only through the context means: the same result as with those samples present.
  const Vec3 bias(0.0, 0.0, 0.05);
  std::vector<Vec3> a = stride(bias);
  std::vector<std::uint8_t> clipped(kN, 0);
  a[200] += Vec3(0.0, 0.0, -30.0);
  clipped[200] = 1;
  RestContext context;
  context.before = 200;
  context.before_mean = bias;
  context.after = 40;
  context.after_mean = bias;
  const Vec3 restored = restore_clipped_velocity(a, clipped, kFs, kRest, context);
  EXPECT_NEAR(restored.z(), 30.0 / kFs, 1e-9);
  EXPECT_LT(end_velocity(a, bias).norm(), 1e-12);
}

TEST(ClippedImpact, NothingToRepairChangesNothing) {
  const std::vector<Vec3> truth = stride(Vec3::Zero());
  std::vector<Vec3> a = truth;
  std::vector<std::uint8_t> clipped(kN, 0);
  EXPECT_EQ(restore_clipped_velocity(a, clipped, kFs, kRest, RestContext{}), Vec3::Zero());
  // The end samples take no share (their trapezoid weight is half); a length mismatch, a bad rate,
  // a too-short stride and non-finite samples are refused.
  clipped.front() = clipped.back() = 1;
  EXPECT_EQ(restore_clipped_velocity(a, clipped, kFs, kRest, RestContext{}), Vec3::Zero());
  clipped[100] = 1;
  std::vector<std::uint8_t> short_flags(kN - 1, 1);
  EXPECT_EQ(restore_clipped_velocity(a, short_flags, kFs, kRest, RestContext{}), Vec3::Zero());
  EXPECT_EQ(restore_clipped_velocity(a, clipped, 0.0, kRest, RestContext{}), Vec3::Zero());
  EXPECT_EQ(restore_clipped_velocity(std::span<Vec3>(a.data(), 2), std::span<const std::uint8_t>(clipped.data(), 2),
                                     kFs, 1, RestContext{}),
            Vec3::Zero());
  for (std::size_t k = 0; k < kN; ++k) EXPECT_EQ(a[k], truth[k]);
  a[50] = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(restore_clipped_velocity(a, clipped, kFs, kRest, RestContext{}), Vec3::Zero());
  EXPECT_EQ(a[100], truth[100]);
}

}  // namespace
}  // namespace gaitd::core
