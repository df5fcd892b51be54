// The predicted noise error against Monte Carlo (METHODS.md "Predicted noise error"): stationary
// AR(1) sensor noise of the three Table 3 profiles through estimate(), for every method, at
// N ∈ {50, 200, 870, 2100}. 12 000 realisations per case (4 000 calls × 3 independent axes): the
// relative standard error of an RMS estimate is 1/sqrt(2M) ≈ 0.65 %, so the 5 % tolerance is ≈ 8 σ.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <gtest/gtest.h>
#include <numbers>
#include <random>
#include <vector>

#include "core/estimate/noise.hpp"
#include "test_support.hpp"

namespace gaitd::core {
namespace {

struct Profile {
  const char* name;
  double density_ug;  // µg/√Hz
  double bandwidth;   // Hz
  double fs;          // Hz
};

constexpr Profile kProfiles[] = {{"XS", 110.0, 30.0, 120.0}, {"LS", 45.0, 200.0, 512.0}, {"WR", 220.0, 200.0, 512.0}};
constexpr std::size_t kCalls = 4000;
constexpr double kTolerance = 0.05;

class Ar1 {
 public:
  Ar1(double sigma, double phi, std::uint64_t seed) : sigma_(sigma), phi_(phi), rng_(seed) {}
  // x[0] from the stationary distribution, x[k] = φ·x[k−1] + sqrt(1−φ²)·σd·w[k].
  void fill(std::vector<Vec3>& out) {
    const double innovation = std::sqrt(1.0 - phi_ * phi_) * sigma_;
    Vec3 x(sigma_ * normal_(rng_), sigma_ * normal_(rng_), sigma_ * normal_(rng_));
    for (std::size_t k = 0; k < out.size(); ++k) {
      if (k > 0) x = phi_ * x + innovation * Vec3(normal_(rng_), normal_(rng_), normal_(rng_));
      out[k] = x;
    }
  }

 private:
  double sigma_, phi_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_;
};

struct Accumulator {
  double sum_sq = 0.0;
  std::size_t count = 0;
  void add(double x) {
    sum_sq += x * x;
    ++count;
  }
  double rms() const { return std::sqrt(sum_sq / static_cast<double>(count)); }
};

// A stroke that fills exactly n samples: 10 % rest at each end, 1 m/s plateau.
test::Stroke stroke_for(std::size_t n, double fs, bool decelerate) {
  test::Stroke s;
  s.fs = fs;
  const double t = static_cast<double>(n - 1) / fs;
  s.margin_s = 0.1 * t;
  s.motion_s = 0.8 * t;
  s.ramp_s = 0.2 * s.motion_s;
  s.distance = 1.0 * (s.motion_s - s.ramp_s);  // 1 m/s: the closure test is ≥ 30 σ away from flipping
  s.decelerate = decelerate;
  return s;
}

TEST(NoiseMonteCarlo, PredictionMatchesSimulationForEveryMethod) {
  std::uint64_t seed = 1000;
  for (const Profile& prof : kProfiles) {
    const double sigma_c = prof.density_ug * 1e-6 * kStandardGravity;
    const double sigma_d = sigma_c * std::sqrt(std::numbers::pi * prof.bandwidth / 2.0);
    const double phi = std::exp(-2.0 * std::numbers::pi * prof.bandwidth / prof.fs);
    for (std::size_t n : {50u, 200u, 870u, 2100u}) {
      EstimatorParams p;
      p.fs = prof.fs;
      p.rest_window = std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(0.1 * static_cast<double>(n))));
      p.ofi_fc = 0.1 * prof.fs / static_cast<double>(n - 1);  // the search's cap for this length
      EstimatorWorkspace ws(n);

      // OFI's branch depends on the data: hold it fixed with a stroke that closes (blend) and one
      // that never stops (direct), and measure estimate(stroke + noise) − estimate(stroke).
      const test::Stroke closing = stroke_for(n, prof.fs, true), open = stroke_for(n, prof.fs, false);
      ASSERT_EQ(closing.samples(), n);
      const std::vector<Vec3> stroke_blend = closing.acceleration(1.0, 1.0);
      const std::vector<Vec3> stroke_direct = open.acceleration(1.0, 1.0);
      auto base_blend = estimate(Method::kOfi, stroke_blend, p, ws);
      auto base_direct = estimate(Method::kOfi, stroke_direct, p, ws);
      ASSERT_TRUE(base_blend && base_direct);
      ASSERT_TRUE(base_blend->ofi_blended[2]);
      ASSERT_FALSE(base_direct->ofi_blended[2]);

      Accumulator acc[kMethodCount + 1];  // index kMethodCount: OFI direct branch
      Ar1 noise(sigma_d, phi, ++seed);
      std::vector<Vec3> a(n), shifted(n);
      for (std::size_t call = 0; call < kCalls; ++call) {
        noise.fill(a);
        for (Method m : kAllMethods) {
          if (m == Method::kOfi) continue;
          auto r = estimate(m, a, p, ws);
          ASSERT_TRUE(r && r->finite);
          for (int l = 0; l < 3; ++l) acc[static_cast<std::size_t>(m)].add(r->displacement[l]);
        }
        for (int branch = 0; branch < 2; ++branch) {
          const std::vector<Vec3>& stroke = branch == 0 ? stroke_blend : stroke_direct;
          const EstimateResult& base = branch == 0 ? *base_blend : *base_direct;
          for (std::size_t k = 0; k < n; ++k) shifted[k] = stroke[k] + a[k];
          auto r = estimate(Method::kOfi, shifted, p, ws);
          ASSERT_TRUE(r && r->finite);
          for (int l = 0; l < 3; ++l) {
            ASSERT_EQ(r->ofi_blended[l], branch == 0) << "the noise flipped the OFI branch";
            acc[branch == 0 ? static_cast<std::size_t>(Method::kOfi) : kMethodCount].add(r->displacement[l] -
                                                                                         base.displacement[l]);
          }
        }
      }

      for (std::size_t i = 0; i <= kMethodCount; ++i) {
        const Method m = i == kMethodCount ? Method::kOfi : kAllMethods[i];
        const bool blend = i == static_cast<std::size_t>(Method::kOfi);
        std::vector<double> c(n);
        ASSERT_TRUE(method_weights(m, n, p, blend, c));
        const double predicted = predicted_noise(c, sigma_d, phi);
        const double simulated = acc[i].rms();
        const char* label = i == kMethodCount ? "ofi(direct)" : (blend ? "ofi(blend)" : method_name(m).data());
        std::printf("%s N=%4zu %-11s predicted %.4e m  simulated %.4e m  ratio %.4f\n", prof.name, n, label, predicted,
                    simulated, simulated / predicted);
        EXPECT_NEAR(simulated / predicted, 1.0, kTolerance) << prof.name << " N=" << n << " " << label;
      }
    }
  }
}

// Motion segmentation's rest windows: the 0.05 s margins inside the segment (at most 10 % of it)
// plus the rest context, 1 s before and as much as the margin after (docs/SEGMENTATION.md). The noise runs continuously
// through context and segment (one AR(1) realisation), as on the stream; the context enters through its means.
TEST(NoiseMonteCarlo, PredictionMatchesSimulationWithRestContext) {
  std::uint64_t seed = 5000;
  for (const Profile& prof : kProfiles) {
    const double sigma_c = prof.density_ug * 1e-6 * kStandardGravity;
    const double sigma_d = sigma_c * std::sqrt(std::numbers::pi * prof.bandwidth / 2.0);
    const double phi = std::exp(-2.0 * std::numbers::pi * prof.bandwidth / prof.fs);
    for (std::size_t n : {50u, 200u, 870u, 2100u}) {
      EstimatorParams p;
      p.fs = prof.fs;
      // The margins, but within the stroke's 10 % of rest at each end.
      p.rest_window = std::min(static_cast<std::size_t>(std::lround(0.05 * prof.fs)), n / 10);
      p.ofi_fc = 0.1 * prof.fs / static_cast<double>(n - 1);
      p.rest_context.before = static_cast<std::size_t>(std::lround(1.0 * prof.fs));
      p.rest_context.after = p.rest_window;
      const std::size_t before = p.rest_context.before, after = p.rest_context.after;
      EstimatorWorkspace ws(n);
      const test::Stroke closing = stroke_for(n, prof.fs, true), open = stroke_for(n, prof.fs, false);
      const std::vector<Vec3> stroke_blend = closing.acceleration(1.0, 1.0);
      const std::vector<Vec3> stroke_direct = open.acceleration(1.0, 1.0);
      auto base_blend = estimate(Method::kOfi, stroke_blend, p, ws);
      auto base_direct = estimate(Method::kOfi, stroke_direct, p, ws);
      auto base_ddi = estimate(Method::kDdi, stroke_blend, p, ws);
      ASSERT_TRUE(base_blend && base_direct && base_ddi);
      ASSERT_TRUE(base_blend->ofi_blended[2]);
      ASSERT_FALSE(base_direct->ofi_blended[2]);

      Accumulator ddi, ofi_blend, ofi_direct;
      Ar1 noise(sigma_d, phi, ++seed);
      std::vector<Vec3> ext(before + n + after), a(n);
      for (std::size_t call = 0; call < kCalls; ++call) {
        noise.fill(ext);
        EstimatorParams q = p;
        q.rest_context.before_mean = q.rest_context.after_mean = Vec3::Zero();
        for (std::size_t i = 0; i < before; ++i) q.rest_context.before_mean += ext[i] / static_cast<double>(before);
        for (std::size_t i = before + n; i < ext.size(); ++i)
          q.rest_context.after_mean += ext[i] / static_cast<double>(after);
        const struct {
          const std::vector<Vec3>* stroke;
          Method method;
          const EstimateResult* base;
          Accumulator* out;
          bool blend;
        } runs[] = {{&stroke_blend, Method::kDdi, &*base_ddi, &ddi, false},
                    {&stroke_blend, Method::kOfi, &*base_blend, &ofi_blend, true},
                    {&stroke_direct, Method::kOfi, &*base_direct, &ofi_direct, false}};
        for (const auto& run : runs) {
          for (std::size_t k = 0; k < n; ++k) a[k] = (*run.stroke)[k] + ext[before + k];
          auto r = estimate(run.method, a, q, ws);
          ASSERT_TRUE(r && r->finite);
          for (int l = 0; l < 3; ++l) {
            if (run.method == Method::kOfi) {
              ASSERT_EQ(r->ofi_blended[l], run.blend) << "the noise flipped the branch";
            }
            run.out->add(r->displacement[l] - run.base->displacement[l]);
          }
        }
      }
      const struct {
        const char* label;
        Method method;
        bool blend;
        const Accumulator* acc;
      } checks[] = {{"ddi", Method::kDdi, false, &ddi},
                    {"ofi(blend)", Method::kOfi, true, &ofi_blend},
                    {"ofi(direct)", Method::kOfi, false, &ofi_direct}};
      for (const auto& check : checks) {
        std::vector<double> c(weight_count(n, p));
        ASSERT_TRUE(method_weights(check.method, n, p, check.blend, c));
        const double predicted = predicted_noise(c, sigma_d, phi);
        const double simulated = check.acc->rms();
        std::printf("%s N=%4zu context %zu+%zu %-11s predicted %.4e m  simulated %.4e m  ratio %.4f\n", prof.name, n,
                    before, after, check.label, predicted, simulated, simulated / predicted);
        EXPECT_NEAR(simulated / predicted, 1.0, kTolerance) << prof.name << " N=" << n << " " << check.label;
      }
    }
  }
}

}  // namespace
}  // namespace gaitd::core
