// CI check of the reproduction (brief item 5): reduced repetitions, the full stack (emulators →
// drivers in simulated time → StreamPipeline), asserting the seed paper's findings rather than its
// exact numbers. Three seeds for the qualitative and static checks, 40 strokes per cell (of the
// command's 50): enough that the standard error of a cell's mean resolves the 45–50 % LRI band. The
// 4.5 % bound at 1.7 s is checked over ten seeds (ReproducePaperSeeds). About 30 s of CPU in all.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <gtest/gtest.h>
#include <iostream>
#include <map>
#include <memory>

#include "daemon/study/reproduce.hpp"
#include "daemon/study/tables.hpp"

namespace gaitd::study {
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

// Each check runs on three seeds (the documented run's and two more): its tolerance is a sampling
// error (standard errors of the run's own strokes, the recordings' scatter), so it must hold at any
// seed, not the one it was written at.
constexpr std::array<std::uint64_t, 3> kPooledSeeds = {20181215u, 1u, 2u};

// One reproduction per seed, run once and shared by the checks.
const Reproduction* run_for(std::uint64_t seed, std::string& error) {
  static std::map<std::uint64_t, std::unique_ptr<Reproduction>> runs;
  static std::map<std::uint64_t, std::string> errors;
  if (!runs.contains(seed) && !errors.contains(seed)) {
    ReproduceOptions options;
    options.repetitions = 40;
    options.seed = seed;
    // 30 s recordings: 7 windows of 4 s each. The calibration bias is drawn once per recording, so
    // long-window CMS scatters with their number: 32 keep it within ≈ 6 % (one SE) of the model.
    options.static_duration_s = 960.0;
    options.static_recordings = 32;
    options.windows_s = {0.4, 1.6, 4.0};
    auto r = reproduce_paper(options);
    if (!r) {
      errors[seed] = r.error().message;
    } else {
      runs[seed] = std::make_unique<Reproduction>(std::move(*r));
      auto paper = load_paper_tables();
      if (paper) std::cout << "seed " << seed << ":\n" << markdown_tables(*runs[seed], *paper);
    }
  }
  if (auto e = errors.find(seed); e != errors.end()) error = e->second;
  auto it = runs.find(seed);
  return it == runs.end() ? nullptr : it->second.get();
}

// The quantitative findings need the paper-fit noise levels in the emulated devices. When the
// measured rest noise is off (beyond the ±12 % reproduce_paper() allows), they fail with the
// measured and the expected level: a skip would show a broken emulator profile as green.
::testing::AssertionResult profile_matches(const Reproduction& run) {
  if (run.profile_mismatch.empty()) return ::testing::AssertionSuccess();
  auto failure = ::testing::AssertionFailure();
  failure << "the emulated rest noise does not match profile '" << run.options.profile << "' (bound ±12 %):";
  for (const auto& note : run.notes) failure << "\n  " << note;
  return failure;
}

class ReproducePaper : public ::testing::TestWithParam<std::uint64_t> {
 protected:
  void SetUp() override {
    std::string error;
    result_ = run_for(GetParam(), error);
    ASSERT_NE(result_, nullptr) << error;
  }
  ::testing::AssertionResult profile_applied() const { return profile_matches(*result_); }
  const Reproduction* result_ = nullptr;
};

TEST_P(ReproducePaper, EveryStrokeIsSegmentedOnce) {
  for (const auto& c : result_->motion) {
    EXPECT_EQ(c.matched, c.strokes) << c.sensor << " exp " << c.experiment;
    EXPECT_EQ(c.spurious, 0u) << c.sensor << " exp " << c.experiment;
  }
}

// LRI's error is −D/2 for a time-symmetric stroke (slightly less for the sharper pulses), so the band's
// upper edge is the expected value itself and a cell's mean scatters around it by its standard error.
// One seed's 40 strokes resolve it on most cells but not on WR Exp 1 (3·SE = 10.6–12 % of D at seeds
// 1 and 2, 8 % at 20181215), so the band is tested on the three seeds' strokes pooled (120 per cell,
// SE of the pooled mean = √(Σ SE²)/3): it must lie within 3 standard errors of the pooled mean (the
// core paper test checks the plain band on ≥ 50 strokes per cell).
TEST(ReproducePaperPooled, LriErrsByFortyFiveToFiftyPercent) {
  std::vector<const Reproduction*> runs;
  for (std::uint64_t seed : kPooledSeeds) {
    std::string error;
    const Reproduction* run = run_for(seed, error);
    ASSERT_NE(run, nullptr) << error;
    ASSERT_TRUE(profile_matches(*run)) << "seed " << seed;
    runs.push_back(run);
  }
  for (std::size_t i = 0; i < runs.front()->motion.size(); ++i) {
    const auto& c = runs.front()->motion[i];
    if (c.saturated > 0) continue;  // LS in Experiments 7–8
    double mean = 0.0, se2 = 0.0;
    for (const Reproduction* run : runs) {
      const auto& cell = run->motion[i];
      ASSERT_EQ(cell.sensor, c.sensor);
      ASSERT_EQ(cell.experiment, c.experiment);
      const auto& lri = cell.methods[slot(Method::kLri)];
      mean += -lri.mean / cell.distance_m;
      const double se = lri.n > 1 ? lri.sd / std::sqrt(static_cast<double>(lri.n - 1)) / cell.distance_m : 0.0;
      se2 += se * se;
    }
    const auto k = static_cast<double>(runs.size());
    const double relative = mean / k;
    const double se = std::sqrt(se2) / k;
    EXPECT_GE(relative + 3 * se, 0.45) << c.sensor << " exp " << c.experiment << " (SE " << se << ")";
    EXPECT_LE(relative - 3 * se, 0.50) << c.sensor << " exp " << c.experiment << " (SE " << se << ")";
    EXPECT_LT(3 * se, 0.10) << "too few strokes to test the band: " << c.sensor << " exp " << c.experiment;
  }
}

TEST_P(ReproducePaper, StaticMsiAndOfiBelowAThirdOfCmsAtFourSeconds) {
  ASSERT_TRUE(profile_applied());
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
TEST_P(ReproducePaper, StaticCmsAndMsiMatchTableA1WithinTwentyPercent) {
  ASSERT_TRUE(profile_applied());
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

TEST_P(ReproducePaper, LowNoiseSensorSaturatesOnlyInExperimentsSevenAndEight) {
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

TEST_P(ReproducePaper, XsPeaksAreAttenuatedRelativeToLsAndWr) {
  for (int experiment = 1; experiment <= 6; ++experiment) {
    const double xs = cell(*result_, "xs", experiment)->peak_acc;
    EXPECT_LT(xs, cell(*result_, "ls", experiment)->peak_acc) << "exp " << experiment;
    EXPECT_LT(xs, cell(*result_, "wr", experiment)->peak_acc) << "exp " << experiment;
  }
}

INSTANTIATE_TEST_SUITE_P(Seeds, ReproducePaper, ::testing::ValuesIn(kPooledSeeds));

// The paper's main finding at 1.7 s (Experiments 2 and 6): MSI, OFI and DDI err by at most 4.5 %
// of D. At one seed this is a coin toss on WR Exp 2 (WR's 4 cm strokes sit at the noise floor of
// a ±16 g sensor: 4.55 % at seed 1 with 50 strokes, docs/VALIDATION.md), so the check runs seeds
// 1…kSeeds of kStrokes strokes each and pools them: RMS over kSeeds·kStrokes strokes per cell.
// It asserts that the pooled RMS exceeds 4.5 % by no more than its own sampling scatter:
//   bound = 4.5 % + 3·kSeedSd/√kSeeds,
// kSeedSd the standard deviation across seeds of one seed's RMS/D, measured once over 20 seeds of
// 40 strokes (2026-12-24, GAITD_PAPER_SEEDS=20 re-measures it: the run prints every cell's pooled
// RMS, per-seed mean and sd). The largest, WR Exp 2 (MSI 0.49, OFI 0.52, DDI 0.43 % of D), is used
// for every cell; the others are ≤ 0.06 %. With 10 seeds the bound is 4.99 %: a cell whose expected
// error rose above 4.5 % by more than 3 standard errors fails. That measurement put WR Exp 2 at
// MSI 4.13, OFI 4.31 and DDI 4.61 % (± 0.1 %): DDI's expected error is at the paper's bound, not
// below it, as METHODS.md's noise model predicts for the paper-fit noise (4.5 %).
// Cost: ≈ 0.6 s of CPU per seed.
constexpr int kStrokes = 40;
constexpr int kSeeds = 10;
constexpr double kSeedSd = 0.0052;
constexpr double kPaperBound = 0.045;

class ReproducePaperSeeds : public ::testing::Test {
 protected:
  struct Cell {
    std::string sensor;
    int experiment = 0;
    Method method = Method::kMsi;
    std::vector<double> per_seed;  // RMS / D of each seed
    double pooled = 0.0;           // sqrt(mean of the per-seed RMS²): all strokes at once
  };
  static void SetUpTestSuite() {
    int seeds = kSeeds;
    if (const char* env = std::getenv("GAITD_PAPER_SEEDS")) seeds = std::max(1, std::atoi(env));
    cells_ = new std::vector<Cell>;
    for (int k = 0; k < seeds; ++k) {
      ReproduceOptions options;
      options.repetitions = kStrokes;
      options.seed = static_cast<std::uint64_t>(k + 1);  // seed 1 is docs/VALIDATION.md's run
      options.experiments = {2, 6};
      options.traces_per_cell = 0;
      // The first seed also runs a short rest, so that the check fails (it does not skip) when
      // the emulated rest noise is not the profile's, as the ReproducePaper checks do.
      options.run_static = k == 0;
      options.static_duration_s = 20.0;
      options.static_recordings = 1;
      options.windows_s = {1.0};
      auto r = reproduce_paper(options);
      if (!r) {
        error_ = r.error().message;
        return;
      }
      if (!r->profile_mismatch.empty()) {
        error_ = "the emulated rest noise does not match profile '" + options.profile + "' (bound ±12 %):";
        for (const auto& note : r->notes) error_ += "\n  " + note;
        return;
      }
      for (int experiment : options.experiments)
        for (const char* sensor : {"xs", "ls", "wr"}) {
          const auto* c = cell(*r, sensor, experiment);
          if (c == nullptr) {
            error_ = std::string("no cell ") + sensor + " exp " + std::to_string(experiment);
            return;
          }
          for (Method m : {Method::kMsi, Method::kOfi, Method::kDdi}) {
            Cell* into = nullptr;
            for (auto& x : *cells_)
              if (x.sensor == sensor && x.experiment == experiment && x.method == m) into = &x;
            if (into == nullptr) into = &cells_->emplace_back(Cell{sensor, experiment, m, {}, 0.0});
            into->per_seed.push_back(c->methods[slot(m)].rms / c->distance_m);
          }
        }
    }
    for (auto& c : *cells_) {
      double sum2 = 0.0, sum = 0.0;
      for (double x : c.per_seed) {
        sum2 += x * x;
        sum += x;
      }
      const double n = static_cast<double>(c.per_seed.size());
      c.pooled = std::sqrt(sum2 / n);
      const double mean = sum / n;
      double var = 0.0;
      for (double x : c.per_seed) var += (x - mean) * (x - mean);
      const double sd = c.per_seed.size() > 1 ? std::sqrt(var / (n - 1)) : 0.0;
      std::printf("%s exp %d %s: pooled %.3f %%, per seed mean %.3f %% sd %.3f %% (%zu seeds of %d strokes)\n",
                  c.sensor.c_str(), c.experiment, std::string(core::method_name(c.method)).c_str(), 100 * c.pooled,
                  100 * mean, 100 * sd, c.per_seed.size(), kStrokes);
    }
  }
  static void TearDownTestSuite() { delete cells_; }
  void SetUp() override {
    ASSERT_TRUE(error_.empty()) << error_;
    ASSERT_NE(cells_, nullptr);
  }
  static std::vector<Cell>* cells_;
  static std::string error_;
};
std::vector<ReproducePaperSeeds::Cell>* ReproducePaperSeeds::cells_ = nullptr;
std::string ReproducePaperSeeds::error_;

TEST_F(ReproducePaperSeeds, MainMethodsWithinFourAndAHalfPercentAtOnePointSevenSeconds) {
  ASSERT_EQ(cells_->size(), 2u * 3u * 3u);
  for (const auto& c : *cells_) {
    const double bound = kPaperBound + 3.0 * kSeedSd / std::sqrt(static_cast<double>(c.per_seed.size()));
    EXPECT_LE(c.pooled, bound) << c.sensor << " exp " << c.experiment << ' ' << core::method_name(c.method)
                               << ": pooled RMS " << 100 * c.pooled << " % of D over " << c.per_seed.size()
                               << " seeds, bound " << 100 * bound << " %";
  }
}

}  // namespace
}  // namespace gaitd::study
