// Noise model: adjoint weights against impulse responses of estimate() (c[k] = D(e_k), the slow
// way), predicted_noise against the explicit quadratic form, and the weight cache.
#include <cmath>
#include <gtest/gtest.h>
#include <random>
#include <vector>

#include "core/estimate/noise.hpp"
#include "core/numeric/integrate.hpp"
#include "test_support.hpp"

namespace gaitd::core {
namespace {

struct Rates {
  double fs;
  double fc;
};

// Impulse-response weights of axis x via estimate(), over every sample the estimate depends on:
// the rest context before (an impulse there moves before_mean by 1/P), the segment, the context
// after. Expects every impulse to take the branch `blend`.
std::vector<double> impulse_weights(Method m, std::size_t n, const EstimatorParams& params, bool blend) {
  EstimatorWorkspace ws(n);
  const std::size_t before = params.rest_context.before, after = params.rest_context.after;
  std::vector<double> c(before + n + after);
  std::vector<Vec3> a(n, Vec3::Zero());
  for (std::size_t i = 0; i < c.size(); ++i) {
    EstimatorParams p = params;
    p.rest_context.before_mean = p.rest_context.after_mean = Vec3::Zero();
    if (i < before) {
      p.rest_context.before_mean.x() = 1.0 / static_cast<double>(before);
    } else if (i < before + n) {
      a[i - before].x() = 1.0;
    } else {
      p.rest_context.after_mean.x() = 1.0 / static_cast<double>(after);
    }
    auto r = estimate(m, a, p, ws);
    EXPECT_TRUE(r);
    c[i] = r->displacement.x();
    if (m == Method::kOfi) {
      EXPECT_EQ(r->ofi_blended[0], blend) << "i=" << i;
    }
    if (i >= before && i < before + n) a[i - before].x() = 0.0;
  }
  return c;
}

double max_abs(const std::vector<double>& x) {
  double m = 0.0;
  for (double v : x) m = std::max(m, std::abs(v));
  return m;
}

TEST(NoiseWeights, AdjointEqualsImpulseResponseForEveryMethodAndBranch) {
  struct Context {
    std::size_t before, after;
  };
  for (const Rates s : {Rates{100.0, 1.0}, Rates{512.0, 0.01}, Rates{120.0, 0.2}}) {
    for (std::size_t n : {2u, 3u, 4u, 5u, 6u, 51u, 100u, 201u}) {
      for (std::size_t rest : {std::size_t{1}, std::max<std::size_t>(1, n / 10), n}) {
        for (const Context ctx : {Context{0, 0}, Context{7, 0}, Context{0, 2}, Context{30, 5}}) {
          EstimatorParams p;
          p.fs = s.fs;
          p.rest_window = rest;
          p.ofi_fc = s.fc;
          p.rest_context.before = ctx.before;
          p.rest_context.after = ctx.after;
          for (Method m : kAllMethods) {
            for (bool blend : {false, true}) {
              if (m != Method::kOfi && blend) continue;
              // close = 1 always blends (|vd(T)| ≤ max|vd|); close = 0 blends only if vd(T) is exactly 0.
              p.ofi_close = blend ? 1.0 : 0.0;
              const std::vector<double> slow = impulse_weights(m, n, p, blend);
              std::vector<double> fast(weight_count(n, p));
              ASSERT_TRUE(method_weights(m, n, p, blend, fast));
              // A displacement weight is naturally O(h·T) (CMS: h·(T − t_k)); weights far below that
              // are cancellation results (OFI on 2 samples) and are compared at that natural scale.
              const double natural = static_cast<double>(n - 1) / (s.fs * s.fs);
              const double tol = 1e-12 * std::max(max_abs(slow), natural);
              for (std::size_t k = 0; k < fast.size(); ++k)
                ASSERT_NEAR(fast[k], slow[k], tol)
                    << method_name(m) << " blend=" << blend << " n=" << n << " rest=" << rest << " fc=" << s.fc
                    << " context " << ctx.before << "+" << ctx.after << " k=" << k;
            }
          }
        }
      }
    }
  }
}

TEST(NoiseWeights, OfiEndVelocityWeightsAreTheImpulseResponseOfVdT) {
  // vd(T) = S(af)[N−1] written out: the padding materialised (long double), Simpson on the result.
  for (const Rates s : {Rates{100.0, 1.0}, Rates{512.0, 0.05}}) {
    for (std::size_t n : {3u, 4u, 51u, 200u}) {
      const std::size_t rest = std::max<std::size_t>(1, n / 10), before = 12, after = 4;
      auto q = butterworth_highpass(s.fc, s.fs);
      ASSERT_TRUE(q);
      auto vd_end = [&](const std::vector<double>& ext) {  // ext = context before | segment | context after
        const std::vector<double> a(ext.begin() + before, ext.end() - after);
        double m_s = 0.0, m_e = 0.0;
        for (std::size_t i = 0; i < before + rest; ++i) m_s += ext[i];
        for (std::size_t i = before + n - rest; i < ext.size(); ++i) m_e += ext[i];
        const std::vector<double> af = test::padded_filtfilt_levels(
            *q, a, m_s / static_cast<double>(before + rest), m_e / static_cast<double>(rest + after), s.fs, s.fc);
        std::vector<double> v(n);
        cumulative_simpson(af, 1.0 / s.fs, v);
        return v[n - 1];
      };
      EstimatorParams p;
      p.fs = s.fs;
      p.rest_window = rest;
      p.ofi_fc = s.fc;
      p.rest_context.before = before;
      p.rest_context.after = after;
      std::vector<double> fast(weight_count(n, p)), ext(fast.size(), 0.0);
      ASSERT_TRUE(ofi_end_velocity_weights(n, p, fast));
      double scale = 0.0;
      for (double x : fast) scale = std::max(scale, std::abs(x));
      for (std::size_t i = 0; i < ext.size(); ++i) {
        ext[i] = 1.0;
        ASSERT_NEAR(fast[i], vd_end(ext), 1e-9 * scale) << "n=" << n << " fc=" << s.fc << " i=" << i;
        ext[i] = 0.0;
      }
      // The cache returns the same vector; the allowance is 4σ of it per global axis.
      NoiseWeightCache cache;
      auto cached = cache.ofi_end_velocity(n, p);
      ASSERT_TRUE(cached);
      EXPECT_EQ(std::vector<double>(cached->begin(), cached->end()), fast);
      Mat3 rotation;
      rotation << 0.0, 0.6, 0.8, 1.0, 0.0, 0.0, 0.0, 0.8, -0.6;
      const Vec3 sigma(0.01, 0.02, 0.03), phi(0.1, 0.5, -0.2);
      const Vec3 allowance = ofi_closure_allowance(fast, rotation, sigma, phi);
      for (int l = 0; l < 3; ++l)
        EXPECT_DOUBLE_EQ(allowance[l], 4.0 * predicted_noise_rotated(fast, rotation.row(l).transpose(), sigma, phi));
      // An unknown σ on sensor axis y: no allowance on the global axes that see it (rows 0 and 2).
      const Vec3 unknown = ofi_closure_allowance(fast, rotation, Vec3(0.01, NAN, 0.03), phi);
      EXPECT_EQ(unknown, Vec3(0.0, allowance[1], 0.0));
    }
  }
}

TEST(NoiseWeights, WeightsReproduceTheEstimateOnAStroke) {
  // D = Σ c·a for the branch the estimator took (both OFI branches, one per axis).
  test::Stroke stroke;
  stroke.fs = 120.0;
  const std::vector<Vec3> closing = stroke.acceleration();
  stroke.decelerate = false;
  const std::vector<Vec3> open = stroke.acceleration();
  const std::size_t n = closing.size();
  std::vector<Vec3> a(n);
  std::mt19937_64 rng(2);
  std::normal_distribution<double> noise(0.0, 0.01);
  for (std::size_t k = 0; k < n; ++k) a[k] = Vec3(open[k].z() + noise(rng), noise(rng), closing[k].z() + noise(rng));
  EstimatorParams p;
  p.fs = stroke.fs;
  p.rest_window = stroke.margin_samples();
  p.ofi_fc = 0.05;
  EstimatorWorkspace ws(n);
  for (Method m : kAllMethods) {
    auto r = estimate(m, a, p, ws);
    ASSERT_TRUE(r);
    for (int l = 0; l < 3; ++l) {
      std::vector<double> c(n);
      ASSERT_TRUE(method_weights(m, n, p, r->ofi_blended[l], c));
      double d = 0.0;
      for (std::size_t k = 0; k < n; ++k) d += c[k] * a[k][l];
      EXPECT_NEAR(d, r->displacement[l], 1e-12 + 1e-10 * std::abs(d)) << method_name(m) << " axis " << l;
    }
  }
}

TEST(NoiseWeights, RejectsWhatEstimateRejects) {
  EstimatorParams p;
  p.fs = 100.0;
  p.rest_window = 3;
  std::vector<double> c(10);
  EXPECT_FALSE(method_weights(Method::kCms, 1, p, false, std::span(c).first(1)));
  EXPECT_FALSE(method_weights(Method::kCms, 10, p, false, std::span(c).first(9)));  // wrong output size
  p.rest_context.after = 2;
  EXPECT_FALSE(method_weights(Method::kCms, 10, p, false, c));  // the context's samples are missing
  std::vector<double> longer(12);
  EXPECT_TRUE(method_weights(Method::kCms, 10, p, false, longer));
  EXPECT_FALSE(ofi_end_velocity_weights(10, p, c));
  p.rest_context.after = 0;
  p.rest_window = 11;
  EXPECT_FALSE(method_weights(Method::kDdi, 10, p, false, c));
  p.rest_window = 3;
  p.ofi_fc = 60.0;
  EXPECT_FALSE(method_weights(Method::kOfi, 10, p, true, c));
  EXPECT_TRUE(method_weights(Method::kMsi, 10, p, false, c));  // OFI parameters do not concern MSI
}

double quadratic_form(const std::vector<double>& c, double sigma, double phi) {
  double q = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i)
    for (std::size_t j = 0; j < c.size(); ++j)
      q += c[i] * c[j] * std::pow(phi, std::abs(static_cast<double>(i) - static_cast<double>(j)));
  return sigma * std::sqrt(q);
}

TEST(NoiseWeights, PredictedNoiseIsTheQuadraticForm) {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> normal;
  for (std::size_t n : {1u, 2u, 17u, 300u}) {
    std::vector<double> c(n);
    for (double& x : c) x = normal(rng);
    for (double phi : {0.0, 0.3, 0.95, 0.999, -0.4}) {
      const double expected = quadratic_form(c, 0.7, phi);
      EXPECT_NEAR(predicted_noise(c, 0.7, phi), expected, 1e-11 * expected) << n << " " << phi;
    }
  }
  EXPECT_EQ(predicted_noise({}, 1.0, 0.5), 0.0);
  const std::vector<double> c = {1.0, 2.0};
  EXPECT_TRUE(std::isnan(predicted_noise(c, -1.0, 0.5)));
  EXPECT_TRUE(std::isnan(predicted_noise(c, 1.0, 1.0)));
  EXPECT_TRUE(std::isnan(predicted_noise(c, 1.0, NAN)));
  EXPECT_TRUE(std::isnan(predicted_noise(c, INFINITY, 0.1)));
}

TEST(NoiseWeights, RotatedNoiseCombinesIndependentAxes) {
  std::vector<double> c(40);
  for (std::size_t k = 0; k < c.size(); ++k) c[k] = std::sin(0.3 * static_cast<double>(k));
  const Vec3 w(0.6, 0.0, 0.8), sigma(0.01, 0.5, 0.02), phi(0.2, 0.9, 0.7);
  const double expected =
      std::sqrt(0.36 * std::pow(quadratic_form(c, 0.01, 0.2), 2) + 0.64 * std::pow(quadratic_form(c, 0.02, 0.7), 2));
  EXPECT_NEAR(predicted_noise_rotated(c, w, sigma, phi), expected, 1e-12 * expected);
  // An axis that does not contribute may have unknown noise.
  EXPECT_NEAR(predicted_noise_rotated(c, w, Vec3(0.01, NAN, 0.02), Vec3(0.2, NAN, 0.7)), expected, 1e-12 * expected);
  EXPECT_TRUE(std::isnan(predicted_noise_rotated(c, Vec3(0.6, 0.1, 0.8), Vec3(0.01, NAN, 0.02), phi)));
}

TEST(NoiseWeightCache, ReturnsTheWeightsAndEvictsTheLeastRecentlyUsed) {
  EstimatorParams p;
  p.fs = 200.0;
  p.rest_window = 10;
  p.ofi_fc = 0.3;
  NoiseWeightCache cache(2);
  // The cached weights equal method_weights() bit for bit; `computed` says whether this lookup
  // had to compute them (a miss) or found them (a hit).
  auto expect_weights = [&](Method m, std::size_t n, bool blend, bool computed) {
    const std::uint64_t before = cache.misses();
    auto got = cache.weights(m, n, p, blend);
    ASSERT_TRUE(got);
    std::vector<double> c(weight_count(n, p));
    ASSERT_TRUE(method_weights(m, n, p, blend, c));
    EXPECT_EQ(std::vector<double>(got->begin(), got->end()), c) << method_name(m) << " n=" << n;
    EXPECT_EQ(cache.misses() - before, computed ? 1u : 0u) << method_name(m) << " n=" << n;
  };
  expect_weights(Method::kOfi, 100, true, true);
  expect_weights(Method::kDdi, 120, false, true);
  expect_weights(Method::kOfi, 100, true, false);  // hit
  expect_weights(Method::kOfi, 100, false, true);  // the other branch: a new key, evicts DDI
  expect_weights(Method::kOfi, 100, true, false);  // still cached
  expect_weights(Method::kDdi, 120, false, true);  // recomputed correctly after its eviction
  // Parameters a method does not use are not part of its key.
  expect_weights(Method::kCms, 90, false, true);
  p.ofi_fc = 1.5;
  p.rest_window = 3;
  expect_weights(Method::kCms, 90, true, false);
  // The rest context sets the length of every method's vector and where DDI's and OFI's rest
  // means spread; one entry serves every context, laid out per lookup, and its means are not
  // part of the key.
  p.rest_context.before = 40;
  expect_weights(Method::kCms, 90, false, false);
  EXPECT_EQ(cache.weights(Method::kCms, 90, p, false)->size(), 130u);
  p.rest_context.before_mean = Vec3(1.0, 2.0, 3.0);
  expect_weights(Method::kCms, 90, false, false);
  expect_weights(Method::kDdi, 90, false, true);
  for (std::size_t after : {0, 1, 7, 51}) {
    p.rest_context.after = after;
    expect_weights(Method::kDdi, 90, false, false);
    EXPECT_EQ(cache.weights(Method::kDdi, 90, p, false)->size(), 130u + after);
  }
  p.rest_context.before = 0;
  expect_weights(Method::kDdi, 90, false, false);
  p.rest_window = 4;  // DDI's end window sets v_e: a new key
  expect_weights(Method::kDdi, 90, false, true);
  // OFI's rest window only sets where its padding levels spread.
  expect_weights(Method::kOfi, 90, true, true);
  p.rest_window = 9;
  p.rest_context = RestContext{12, Vec3::Zero(), 5, Vec3::Zero()};
  expect_weights(Method::kOfi, 90, true, false);
  {
    const std::uint64_t before = cache.misses();
    auto got = cache.ofi_end_velocity(90, p);
    ASSERT_TRUE(got);
    std::vector<double> c(weight_count(90, p));
    ASSERT_TRUE(ofi_end_velocity_weights(90, p, c));
    EXPECT_EQ(std::vector<double>(got->begin(), got->end()), c);
    p.rest_context.after = 30;
    got = cache.ofi_end_velocity(90, p);
    ASSERT_TRUE(got);
    c.resize(weight_count(90, p));
    ASSERT_TRUE(ofi_end_velocity_weights(90, p, c));
    EXPECT_EQ(std::vector<double>(got->begin(), got->end()), c);
    EXPECT_EQ(cache.misses() - before, 1u);
  }
}

TEST(NoiseWeightCache, ReportsErrorsWithoutCachingThem) {
  NoiseWeightCache cache(4);
  EstimatorParams p;
  p.fs = 100.0;
  p.rest_window = 5;
  p.ofi_fc = 70.0;
  EXPECT_FALSE(cache.weights(Method::kOfi, 50, p, true));
  EXPECT_FALSE(cache.weights(Method::kOfi, 50, p, true));
  p.ofi_fc = 0.5;
  EXPECT_TRUE(cache.weights(Method::kOfi, 50, p, true));
  EXPECT_FALSE(cache.weights(Method::kCms, 1, p, false));
  auto huge = cache.weights(Method::kCms, std::size_t{1} << 40, p, false);  // refused, not bad_alloc
  ASSERT_FALSE(huge);
  EXPECT_EQ(huge.error().code, Errc::kOutOfRange);
}

}  // namespace
}  // namespace gaitd::core
