// CI check of the reproduction (brief item 5): reduced repetitions, fixed seed, the full stack
// (emulators → drivers in simulated time → StreamPipeline), asserting the seed paper's qualitative
// findings rather than its exact numbers. 40 strokes per cell (of the command's 50): enough that the
// standard error of a cell's mean resolves the 45–50 % LRI band; the whole run takes a few seconds.
#include <cmath>
#include <gtest/gtest.h>
#include <iostream>

#include "daemon/offline/reproduce.hpp"

namespace gaitd::offline {
namespace {

using core::Method;

constexpr std::size_t slot(Method m) {
  for (std::size_t i = 0; i < kPaperMethods.size(); ++i)
    if (kPaperMethods[i] == m) return i;
  return 0;
}

const MotionCell* cell(const Reproduction& r, const std::string& sensor, int experiment) {
  for (const auto& c : r.motion)
    if (c.sensor == sensor && c.experiment == experiment) return &c;
  return nullptr;
}

const StaticCell* static_cell(const Reproduction& r, const std::string& sensor, double window) {
  for (const auto& c : r.statics)
    if (c.sensor == sensor && std::abs(c.window_s - window) < 1e-9) return &c;
  return nullptr;
}

class ReproducePaper : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ReproduceOptions options;
    options.repetitions = 40;
    options.seed = 20181215;
    // 30 s recordings: 7 windows of 4 s each. The calibration bias is drawn once per recording, so
    // long-window CMS scatters with their number: 32 keep it within ≈ 6 % (one SE) of the model.
    options.static_duration_s = 960.0;
    options.static_recordings = 32;
    options.windows_s = {0.4, 1.6, 4.0};
    auto r = reproduce_paper(options);
    if (!r) {
      error_ = r.error().message;
      return;
    }
    result_ = new Reproduction(std::move(*r));
    auto paper = load_paper_tables();
    if (paper) std::cout << markdown_tables(*result_, *paper);
  }
  static void TearDownTestSuite() { delete result_; }
  void SetUp() override { ASSERT_NE(result_, nullptr) << error_; }
  // The quantitative findings need the paper-fit noise levels in the emulated devices.
  static bool profile_missing() { return !result_->profile_mismatch.empty(); }
  static Reproduction* result_;
  static std::string error_;
};
Reproduction* ReproducePaper::result_ = nullptr;
std::string ReproducePaper::error_;

TEST_F(ReproducePaper, EveryStrokeIsSegmentedOnce) {
  for (const auto& c : result_->motion) {
    EXPECT_EQ(c.matched, c.strokes) << c.sensor << " exp " << c.experiment;
    EXPECT_EQ(c.spurious, 0u) << c.sensor << " exp " << c.experiment;
  }
}

TEST_F(ReproducePaper, LriErrsByFortyFiveToFiftyPercent) {
  if (profile_missing()) GTEST_SKIP() << "the emulators ignore EmulatorConfig::profile: " << result_->notes.front();
  for (const auto& c : result_->motion) {
    if (c.saturated > 0) continue;  // LS in Experiments 7–8
    // LRI's error is −D/2 for a time-symmetric stroke (slightly less for the sharper pulses), so the
    // band's upper edge is the expected value itself: with 8 strokes the sample mean scatters by its
    // standard error around it (2–3 % of D on LS/WR). The band must lie within 3 standard errors of
    // the measured mean (the core paper test checks the plain band on ≥ 50 strokes per cell).
    const auto& lri = c.methods[slot(Method::kLri)];
    const double relative = -lri.mean / c.distance_m;
    const double se = lri.n > 1 ? lri.sd / std::sqrt(static_cast<double>(lri.n - 1)) / c.distance_m : 0.0;
    EXPECT_GE(relative + 3 * se, 0.45) << c.sensor << " exp " << c.experiment << " (SE " << se << ")";
    EXPECT_LE(relative - 3 * se, 0.50) << c.sensor << " exp " << c.experiment << " (SE " << se << ")";
    EXPECT_LT(3 * se, 0.10) << "too few strokes to test the band: " << c.sensor << " exp " << c.experiment;
  }
}

TEST_F(ReproducePaper, MainMethodsWithinFourAndAHalfPercentAtOnePointSevenSeconds) {
  if (profile_missing()) GTEST_SKIP() << "the emulators ignore EmulatorConfig::profile: " << result_->notes.front();
  for (int experiment : {2, 6})
    for (const char* sensor : {"xs", "ls", "wr"}) {
      const auto* c = cell(*result_, sensor, experiment);
      ASSERT_NE(c, nullptr);
      for (Method m : {Method::kMsi, Method::kOfi, Method::kDdi})
        EXPECT_LE(c->methods[slot(m)].rms / c->distance_m, 0.045)
            << sensor << " exp " << experiment << ' ' << core::method_name(m);
    }
}

TEST_F(ReproducePaper, StaticMsiAndOfiBelowAThirdOfCmsAtFourSeconds) {
  if (profile_missing()) GTEST_SKIP() << "the emulators ignore EmulatorConfig::profile: " << result_->notes.front();
  for (const char* sensor : {"xs", "ls", "wr"}) {
    const auto* c = static_cell(*result_, sensor, 4.0);
    ASSERT_NE(c, nullptr);
    ASSERT_GT(c->windows, 30u);
    const double cms = c->methods[slot(Method::kCms)].rms;
    EXPECT_LT(c->methods[slot(Method::kMsi)].rms, cms / 3) << sensor;
    EXPECT_LT(c->methods[slot(Method::kOfi)].rms, cms / 3) << sensor;
  }
}

// The paper-fit profiles through the full stack (emulator bytes → driver → calibration → fixed
// segmentation → estimators) against Table A1 within ±20 % (issue 6 §2), where this run's sampling
// error is a few per cent: CMS and MSI at 0.4 s, MSI at 1.6 s. CMS at 1.6 s is left out: half its
// variance there is the calibration's residual bias, drawn once per recording, so with 32
// recordings its RMS scatters by ≈ 7 % around the model. The fit's model is held to ±20 % at every
// t ≤ 2 s by test_paper_fit, and the default `reproduce` run (10 recordings of 60 s) in
// docs/VALIDATION.md shows the full stack within 0.88–1.13× of the paper there.
TEST_F(ReproducePaper, StaticCmsAndMsiMatchTableA1WithinTwentyPercent) {
  if (profile_missing()) GTEST_SKIP() << "the emulators ignore EmulatorConfig::profile: " << result_->notes.front();
  auto paper = load_paper_tables();
  ASSERT_TRUE(paper) << paper.error().message;
  const std::array<std::pair<double, Method>, 3> points = {
      {{0.4, Method::kCms}, {0.4, Method::kMsi}, {1.6, Method::kMsi}}};
  for (const char* sensor : {"xs", "ls", "wr"})
    for (const auto& [window, m] : points) {
      const auto* c = static_cell(*result_, sensor, window);
      const auto* p = paper->find_static(sensor, window);
      ASSERT_NE(c, nullptr);
      ASSERT_NE(p, nullptr);
      const double ratio = c->methods[slot(m)].rms / p->rms_m[slot(m)];
      EXPECT_NEAR(ratio, 1.0, 0.2) << sensor << " t=" << window << ' ' << core::method_name(m);
    }
}

TEST_F(ReproducePaper, LowNoiseSensorSaturatesOnlyInExperimentsSevenAndEight) {
  for (int experiment = 1; experiment <= 8; ++experiment) {
    const auto* c = cell(*result_, "ls", experiment);
    ASSERT_NE(c, nullptr);
    if (experiment >= 7)
      EXPECT_EQ(c->saturated, c->matched) << "exp " << experiment;
    else
      EXPECT_EQ(c->saturated, 0u) << "exp " << experiment;
    EXPECT_EQ(cell(*result_, "wr", experiment)->saturated, 0u) << "exp " << experiment;
  }
}

TEST_F(ReproducePaper, XsPeaksAreAttenuatedRelativeToLsAndWr) {
  for (int experiment = 1; experiment <= 6; ++experiment) {
    const double xs = cell(*result_, "xs", experiment)->peak_acc;
    EXPECT_LT(xs, cell(*result_, "ls", experiment)->peak_acc) << "exp " << experiment;
    EXPECT_LT(xs, cell(*result_, "wr", experiment)->peak_acc) << "exp " << experiment;
  }
}

}  // namespace
}  // namespace gaitd::offline
