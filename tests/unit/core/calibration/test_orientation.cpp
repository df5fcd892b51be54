// Orientation calibration: TRIAD, gravity-only, rest statistics and rest detection, on exact
// vectors and on the simulator's output.
#include <Eigen/Geometry>
#include <cmath>
#include <gtest/gtest.h>
#include <limits>
#include <random>
#include <vector>

#include "core/calibration/orientation.hpp"
#include "core/sample.hpp"
#include "core/sim/sensor_model.hpp"

namespace gaitd::core {
namespace {

const Vec3 kField(0.2, 0.0, -0.44);  // gauss: 0.2 north, 0.44 down (inclination ≈ 66°)

Mat3 random_rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized().toRotationMatrix();
}

TEST(Triad, RecoversKnownRotations) {
  std::mt19937_64 rng(2024);
  for (int i = 0; i < 50; ++i) {
    const Mat3 m = random_rotation(rng);  // sensor → global
    const Vec3 mg = m.transpose() * Vec3(0, 0, kStandardGravity);
    for (const double scale : {1.0, 1000.0}) {  // magnetometers in a.u. are fine: only the direction counts
      const Vec3 mm = m.transpose() * kField * scale;
      auto r = triad(mg, mm);
      ASSERT_TRUE(r) << r.error().message;
      EXPECT_LT((*r - m).cwiseAbs().maxCoeff(), 1e-9) << i;
      EXPECT_LT((*r * r->transpose() - Mat3::Identity()).norm(), 1e-12);
      EXPECT_NEAR(r->determinant(), 1.0, 1e-12);
    }
  }
}

TEST(Triad, GlobalFrameIsNorthWestUp) {
  // Sensor aligned with the global frame: identity.
  auto r = triad(Vec3(0, 0, 9.81), kField);
  ASSERT_TRUE(r);
  EXPECT_LT((*r - Mat3::Identity()).norm(), 1e-12);
  // Sensor x pointing west (sensor rotated +90° about up): the field's north lies along sensor −y.
  auto west = triad(Vec3(0, 0, 9.81), Vec3(0.0, -0.2, -0.44));
  ASSERT_TRUE(west);
  EXPECT_LT(((*west) * Vec3::UnitX() - Vec3::UnitY()).norm(), 1e-12);
}

TEST(Triad, RejectsBadVectors) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Vec3 g(0, 0, 9.81);
  struct Case {
    Vec3 mg, mm;
  };
  for (const Case& c : {Case{Vec3::Zero(), kField}, Case{g, Vec3::Zero()}, Case{Vec3(nan, 0, 9.81), kField},
                        Case{g, Vec3(0.2, INFINITY, 0)}, Case{g, Vec3(0, 0, -0.5)}, Case{g, 3.0 * g},
                        Case{Vec3(1, 2, 3), Vec3(-2, -4, -6)}}) {
    auto r = triad(c.mg, c.mm);
    ASSERT_FALSE(r) << c.mg.transpose() << " / " << c.mm.transpose();
    EXPECT_EQ(r.error().code, Errc::kInvalidArgument);
    EXPECT_FALSE(r.error().message.empty());
  }
}

TEST(GravityOnly, RecoversTheVertical) {
  std::mt19937_64 rng(7);
  std::vector<Vec3> gravities = {Vec3(0, 0, 9.81), Vec3(0, 0, -9.81), Vec3(9.81, 0, 0), Vec3(0, 1e-9, -9.81)};
  for (int i = 0; i < 50; ++i) gravities.push_back(random_rotation(rng).transpose() * Vec3(0, 0, 9.8));
  for (const Vec3& mg : gravities) {
    auto r = gravity_only(mg);
    ASSERT_TRUE(r);
    // Near upside down the minimal rotation is ill-conditioned (its axis is arbitrary): 1e-9.
    EXPECT_LT((*r * mg.normalized() - Vec3::UnitZ()).norm(), 1e-9) << mg.transpose();
    EXPECT_LT((*r * r->transpose() - Mat3::Identity()).norm(), 1e-12);
    EXPECT_NEAR(r->determinant(), 1.0, 1e-12);
  }
  EXPECT_FALSE(gravity_only(Vec3::Zero()));
  EXPECT_FALSE(gravity_only(Vec3(0, std::nan(""), 1)));
}

std::vector<CalibratedSample> window_of(const std::vector<Vec3>& acc, bool mag = false) {
  std::vector<CalibratedSample> w;
  for (std::size_t k = 0; k < acc.size(); ++k) {
    CalibratedSample s;
    s.t = static_cast<double>(k) * 0.01;
    s.acc = acc[k];
    if (mag) {
      s.flags |= kMagValid;
      s.mag = kField;
    }
    w.push_back(s);
  }
  return w;
}

TEST(RestStatistics, ComputesSigmaPhiAndSpreadByDefinition) {
  const std::vector<double> x = {1.0, 3.0, 2.0, 5.0, 4.0, 4.0, 6.0, 7.0, 5.0, 3.0};
  std::vector<Vec3> acc;
  for (double v : x) acc.emplace_back(v, -2.0 * v, 0.25);
  auto st = rest_statistics(window_of(acc));
  ASSERT_TRUE(st);
  double mean = 0;
  for (double v : x) mean += v;
  mean /= x.size();
  double c0 = 0, c1 = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    c0 += (x[k] - mean) * (x[k] - mean);
    if (k > 0) c1 += (x[k] - mean) * (x[k - 1] - mean);
  }
  EXPECT_EQ(st->samples, 10u);
  EXPECT_EQ(st->mag_samples, 0u);
  EXPECT_NEAR(st->mean_acc.x(), mean, 1e-15);
  EXPECT_NEAR(st->sigma.x(), std::sqrt(c0 / 9.0), 1e-14);
  EXPECT_NEAR(st->sigma.y(), 2.0 * std::sqrt(c0 / 9.0), 1e-14);
  EXPECT_EQ(st->sigma.z(), 0.0);
  EXPECT_NEAR(st->phi.x(), c1 / c0, 1e-14);
  EXPECT_NEAR(st->phi.y(), c1 / c0, 1e-14);
  EXPECT_EQ(st->phi.z(), 0.0);         // constant axis
  EXPECT_DOUBLE_EQ(st->spread, 12.0);  // y: −14 … −2
  // An alternating signal has negative lag-1 correlation: clamped to 0.
  std::vector<Vec3> alt;
  for (int k = 0; k < 20; ++k) alt.push_back(Vec3::Constant(k % 2 == 0 ? 1.0 : -1.0));
  auto a = rest_statistics(window_of(alt));
  ASSERT_TRUE(a);
  EXPECT_EQ(a->phi, Vec3::Zero());
  // A ramp has lag-1 correlation near 1: clamped to 0.9999 at most.
  std::vector<Vec3> ramp;
  for (int k = 0; k < 100000; ++k) ramp.push_back(Vec3::Constant(k));
  auto r = rest_statistics(window_of(ramp));
  ASSERT_TRUE(r);
  EXPECT_LE(r->phi.maxCoeff(), 0.9999);
}

TEST(RestStatistics, RejectsShortAndNonFiniteWindows) {
  auto short_window = rest_statistics(window_of(std::vector<Vec3>(7, Vec3(0, 0, 9.8))));
  ASSERT_FALSE(short_window);
  EXPECT_EQ(short_window.error().code, Errc::kInvalidArgument);
  std::vector<Vec3> acc(20, Vec3(0, 0, 9.8));
  acc[13].y() = std::nan("");
  auto bad = rest_statistics(window_of(acc));
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("sample 13"), std::string::npos) << bad.error().message;
  EXPECT_FALSE(rest_statistics({}));
}

// The real chain: simulator → intrinsic calibration → 1 s rest window.
std::vector<CalibratedSample> simulate(const std::string& profile_id, const std::string& scenario, const Mat3& m,
                                       double t0, double t1, std::uint64_t seed, bool mag = true) {
  auto profile = sim::sensor_profile(profile_id);
  auto sc = sim::Scenario::parse(scenario);
  sim::SensorSimulator simulator(*profile, *sc, m, seed);
  std::vector<CalibratedSample> w;
  for (;;) {
    const sim::SimulatedSample s = simulator.next();
    if (s.t >= t1) break;
    if (s.t < t0) continue;
    CalibratedSample c;
    c.t = s.t;
    c.acc = s.quantised;
    c.mag = s.mag;
    c.flags = mag ? kMagValid : 0u;
    w.push_back(c);
  }
  return w;
}

TEST(CalibrateOrientation, RecoversTheMountingFromSimulatedRest) {
  std::mt19937_64 rng(99);
  for (const char* id : {"xs", "ls", "wr"}) {
    for (int i = 0; i < 5; ++i) {
      const Mat3 m = random_rotation(rng);
      // Noise only: the full rotation to the noise of a 1 s average.
      const auto clean = simulate(std::string(id) + ":noise", "paper", m, 0.5, 1.5, 100 + i);
      auto c = calibrate_orientation(clean, 0.5);
      ASSERT_TRUE(c) << c.error().message;
      EXPECT_TRUE(c->used_magnetometer);
      EXPECT_LT(Eigen::AngleAxisd(Mat3(c->rotation * m.transpose())).angle(), 2e-3) << id;
      const double sd = sim::sensor_profile(id)->info.datasheet_sigma();
      EXPECT_NEAR(c->gravity, kStandardGravity, 5.0 * sd / std::sqrt(static_cast<double>(clean.size())));
      // With the bias terms: a horizontal bias b tilts the vertical by ≈ |b|/g (and, through the
      // field's inclination, the heading by more); the vertical must stay within that.
      const auto window = simulate(id, "paper", m, 0.5, 1.5, 100 + i);
      auto o = calibrate_orientation(window, 0.5);
      ASSERT_TRUE(o) << o.error().message;
      EXPECT_TRUE(o->used_magnetometer);
      const double bias = 4.0 * sim::sensor_profile(id)->bias_sigma;
      const Vec3 up_in_sensor = m.transpose() * Vec3::UnitZ();
      EXPECT_LT((o->rotation * up_in_sensor - Vec3::UnitZ()).norm(), bias / kStandardGravity + 1e-3) << id;
      EXPECT_NEAR(o->gravity, kStandardGravity, bias);
      // Gravity removed: the motion acceleration at rest averages to zero on every axis.
      Vec3 mean = Vec3::Zero();
      for (const auto& s : window) mean += motion_acceleration(*o, s.acc);
      mean /= static_cast<double>(window.size());
      EXPECT_LT(mean.norm(), 1e-9);
      EXPECT_EQ(o->rest.samples, window.size());
    }
  }
}

TEST(CalibrateOrientation, GravityOnlyWithoutAMagnetometerOnEverySample) {
  const Mat3 m = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  auto window = simulate("ls:noise", "static", m, 0.0, 1.0, 3);
  window[100].flags = 0;  // one sample without magnetometer
  auto o = calibrate_orientation(window, 0.5);
  ASSERT_TRUE(o);
  EXPECT_FALSE(o->used_magnetometer);
  EXPECT_EQ(o->rest.mag_samples, window.size() - 1);
  // The vertical is exact (to noise); heading is arbitrary.
  const Vec3 up_in_sensor = m.transpose() * Vec3::UnitZ();
  EXPECT_LT((o->rotation * up_in_sensor - Vec3::UnitZ()).norm(), 1e-3);
}

// Rest statistics measured on the calibration window are the noise model's σd and φ.
TEST(CalibrateOrientation, MeasuresTheRestNoise) {
  const auto window = simulate("xs:noise", "static", Mat3::Identity(), 0.0, 60.0, 8);
  auto o = calibrate_orientation(window, 1.0);
  ASSERT_TRUE(o);
  const sim::SensorProfile p = *sim::sensor_profile("xs");
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(o->rest.sigma[i] / p.info.datasheet_sigma(), 1.0, 0.03);
    EXPECT_NEAR(o->rest.phi[i], p.info.datasheet_phi(), 0.04);
  }
}

TEST(CalibrateOrientation, RefusesMotion) {
  // A window over Experiment 6's up stroke (onset at 2.5 s).
  const auto window = simulate("ls", "paper:exp6", Mat3::Identity(), 2.0, 3.0, 1);
  auto o = calibrate_orientation(window, 0.1);
  ASSERT_FALSE(o);
  EXPECT_EQ(o.error().code, Errc::kNotAtRest);
  EXPECT_NE(o.error().message.find("spread"), std::string::npos);
  auto st = rest_statistics(window);
  ASSERT_TRUE(st);
  EXPECT_GT(st->spread, 5.0);
  char spread[32];
  std::snprintf(spread, sizeof spread, "%.6g", st->spread);
  EXPECT_NE(o.error().message.find(spread), std::string::npos) << o.error().message;
  // The same sensor at rest passes the same limit.
  EXPECT_TRUE(calibrate_orientation(simulate("ls", "paper:exp6", Mat3::Identity(), 0.5, 1.5, 1), 0.1));
}

TEST(CalibrateOrientation, RejectsBadInput) {
  const auto window = simulate("ls", "static", Mat3::Identity(), 0.0, 1.0, 1);
  EXPECT_EQ(calibrate_orientation(window, std::nan("")).error().code, Errc::kInvalidArgument);
  EXPECT_EQ(calibrate_orientation(window, -1.0).error().code, Errc::kInvalidArgument);
  EXPECT_EQ(calibrate_orientation(std::span(window).first(5), 1.0).error().code, Errc::kInvalidArgument);
  // Free fall: zero gravity, no orientation.
  auto zero = window_of(std::vector<Vec3>(20, Vec3::Zero()), true);
  EXPECT_EQ(calibrate_orientation(zero, 1.0).error().code, Errc::kInvalidArgument);
  // Magnetometer parallel to gravity.
  auto parallel = window_of(std::vector<Vec3>(20, Vec3(0, 0, 9.8)), true);
  for (auto& s : parallel) s.mag = Vec3(0, 0, 0.5);
  auto p = calibrate_orientation(parallel, 1.0);
  ASSERT_FALSE(p);
  EXPECT_NE(p.error().message.find("parallel"), std::string::npos);
  // A non-finite magnetometer reading does not count as valid: gravity only.
  auto nan_mag = window_of(std::vector<Vec3>(20, Vec3(0, 0, 9.8)), true);
  nan_mag[3].mag.x() = std::nan("");
  auto g = calibrate_orientation(nan_mag, 1.0);
  ASSERT_TRUE(g);
  EXPECT_FALSE(g->used_magnetometer);
}

}  // namespace
}  // namespace gaitd::core
