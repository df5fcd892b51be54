// The seed paper's motion experiments, simulated: noise-only sensors (bias terms 0) on the robot
// strokes of Table 2, through the whole chain — simulator → device counts → intrinsic calibration
// → TRIAD on the first rest second → motion segmentation → core::estimate (rest window = margin,
// OFI cut-off from ofi_search on the first stroke). 50 strokes (25 up, 25 down) per experiment
// and profile. Checks the paper's findings (METHODS.md "What the paper measured"): LRI errs by
// 45–50 % of the distance on every experiment; MSI, OFI and DDI stay within 4.5 % RMS at 1.7 s
// (Experiments 2 and 6) on every profile. Also prints the noise model's prediction
// (core/estimate/noise.hpp, for each segment's N, rest context and OFI branch) next to the
// measured errors: the full table is in docs/SEGMENTATION.md.
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdio>
#include <gtest/gtest.h>

#include "core/estimate/estimators.hpp"
#include "core/estimate/noise.hpp"
#include "core/estimate/ofi_search.hpp"
#include "core/result.hpp"
#include "core/segment/segmenter.hpp"
#include "tests/unit/core/segment/chain.hpp"

namespace gaitd::core {
namespace {

constexpr int kPeriods = 25;  // two strokes per period
constexpr std::array<Method, 5> kMethods = {Method::kCms, Method::kLri, Method::kMsi, Method::kOfi, Method::kDdi};

struct Stats {
  int strokes = 0;
  int saturated = 0;
  std::array<double, 5> sum_abs{};   // Σ |error| / |D|
  std::array<double, 5> sum_sq{};    // Σ (error / D)²
  std::array<double, 5> sum_pred{};  // Σ (predicted noise / D)²
  double ofi_fc = 0.0;
  double mean_abs(std::size_t m) const { return sum_abs[m] / strokes; }
  double rms(std::size_t m) const { return std::sqrt(sum_sq[m] / strokes); }
  double predicted(std::size_t m) const { return std::sqrt(sum_pred[m] / strokes); }
};

Stats run_experiment(const std::string& profile, int experiment) {
  test::ChainOptions opt;
  opt.profile = profile + ":noise";
  opt.scenario = "paper:exp" + std::to_string(experiment);
  opt.repeat = true;
  opt.seed = 1000 + 10 * experiment;
  opt.mounting = (Eigen::AngleAxisd(1.1, Vec3::UnitZ()) * Eigen::AngleAxisd(0.25, Vec3::UnitY())).toRotationMatrix();
  const double period = sim::Scenario::parse(opt.scenario)->period();
  opt.duration = kPeriods * period;
  const test::Chain chain = test::run_chain(opt);

  const PipelineConfig config;
  Segmenter segmenter(config.segmentation, config.ddi_window_s, chain.fs, chain.sigma);
  EstimatorWorkspace workspace(segmenter.capacity());
  // Noise of the vertical component: variance-weighted mix of the sensor axes (the pipeline's rule).
  const Vec3 w = chain.orientation.rotation.row(2).transpose();
  const Vec3 sigma = chain.orientation.rest.sigma, phi = chain.orientation.rest.phi;
  const double var = (w.array().square() * sigma.array().square()).sum();
  const double phi_z = (w.array().square() * sigma.array().square() * phi.array()).sum() / var;

  Stats stats;
  std::optional<double> fc;
  std::vector<double> weights(segmenter.capacity() + 3 * static_cast<std::size_t>(chain.fs));  // + rest context ≤ 2.1 s
  const auto& strokes = chain.scenario.strokes();
  std::size_t index = 0;
  for (std::size_t k = static_cast<std::size_t>(chain.fs); k < chain.samples.size(); ++k) {
    if (segmenter.push(chain.samples[k]) != SegmentEvent::kClosed) continue;
    const ClosedSegment& seg = segmenter.closed();
    const sim::Stroke& stroke = strokes[index % strokes.size()];
    const double offset = period * static_cast<double>(index / strokes.size());
    ++index;
    // The segment is this stroke with its margins.
    EXPECT_NEAR(seg.t_start, stroke.t_start + offset - 0.05, 0.05);
    EXPECT_NEAR(seg.t_end, stroke.t_end + offset + 0.05, 0.05);
    if (!fc) {
      auto search = ofi_search(seg.acc, chain.fs, Axis::kZ, seg.rest_window, config.ofi, std::sqrt(var), phi_z,
                               workspace, seg.context);
      EXPECT_TRUE(search) << search.error().message;
      if (!search) return stats;
      fc = search->fc;
      stats.ofi_fc = *fc;
    }
    EstimatorParams params;
    params.fs = chain.fs;
    params.rest_window = seg.rest_window;
    params.rest_context = seg.context;
    params.ofi_fc = *fc;
    params.ofi_close = config.ofi.close;
    params.ofi_beta = config.ofi.beta;
    {
      // OFI's closure allowance, as the pipeline computes it (core/pipeline/stream_pipeline.cpp).
      const std::span<double> cv(weights.data(), weight_count(seg.acc.size(), params));
      auto okv = ofi_end_velocity_weights(seg.acc.size(), params, cv);
      EXPECT_TRUE(okv) << okv.error().message;
      params.ofi_allowance = ofi_closure_allowance(cv, chain.orientation.rotation, sigma, phi);
    }
    for (std::size_t m = 0; m < kMethods.size(); ++m) {
      auto est = estimate(kMethods[m], seg.acc, params, workspace);
      EXPECT_TRUE(est && est->finite);
      if (!est) return stats;
      const double rel = (est->displacement.z() - stroke.distance) / std::abs(stroke.distance);
      stats.sum_abs[m] += std::abs(rel);
      stats.sum_sq[m] += rel * rel;
      const std::span<double> c(weights.data(), weight_count(seg.acc.size(), params));
      EXPECT_TRUE(method_weights(kMethods[m], seg.acc.size(), params, est->ofi_blended[2], c));
      const double predicted = predicted_noise_rotated(c, w, sigma, phi) / std::abs(stroke.distance);
      stats.sum_pred[m] += predicted * predicted;
    }
    if ((seg.quality & kQualitySaturated) != 0) ++stats.saturated;
    ++stats.strokes;
  }
  EXPECT_EQ(index, kPeriods * strokes.size());
  return stats;
}

TEST(PaperReproduction, MotionExperiments) {
  std::printf(
      "profile exp  T(s) strokes sat  fc(Hz) | mean|err| %%: CMS    LRI    MSI    OFI    DDI"
      " | RMS err %%:  CMS    LRI    MSI    OFI    DDI | predicted noise %%: MSI OFI DDI\n");
  for (const char* profile : {"xs", "ls", "wr"}) {
    for (int e = 1; e <= 8; ++e) {
      const Stats s = run_experiment(profile, e);
      SCOPED_TRACE(std::string(profile) + " experiment " + std::to_string(e));
      ASSERT_GE(s.strokes, 50);
      const sim::PaperStroke ps = *sim::paper_stroke(e);
      std::printf("%-7s %3d %5.3f %7d %4d %7.4f |", profile, e, ps.motion_time + 0.1, s.strokes, s.saturated, s.ofi_fc);
      for (std::size_t m = 0; m < kMethods.size(); ++m) std::printf(" %6.2f", 100 * s.mean_abs(m));
      std::printf(" |");
      for (std::size_t m = 0; m < kMethods.size(); ++m) std::printf(" %6.2f", 100 * s.rms(m));
      std::printf(" |");
      for (std::size_t m : {2u, 3u, 4u}) std::printf(" %6.2f", 100 * s.predicted(m));
      std::printf("\n");
      // LRI: the multiplicative reset returns D/2 for a time-symmetric velocity; the sharper
      // acceleration pulse makes it slightly less than 50 % (seed: ≈ 47 %). The ±2 g sensor
      // saturates in Experiments 7–8 (as in the paper, which rejected them): every segment is
      // flagged, and the clipped acceleration is not the stroke's.
      const bool saturates = std::string(profile) == "ls" && e >= 7;
      EXPECT_EQ(s.saturated, saturates ? s.strokes : 0);
      if (!saturates) {
        EXPECT_GE(s.mean_abs(1), 0.45);
        EXPECT_LE(s.mean_abs(1), 0.50);
      }
      if (e == 2 || e == 6) {
        // The paper's bound for the three main methods (issues 2 and 6): RMS ≤ 4.5 % at 1.7 s.
        for (std::size_t m : {2u, 3u, 4u})
          EXPECT_LE(s.rms(m), 0.045) << method_name(kMethods[m]) << " predicted " << s.predicted(m);
      }
    }
  }
}

}  // namespace
}  // namespace gaitd::core
