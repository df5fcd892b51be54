// Throughput of the estimators (docs/PERFORMANCE.md, "Estimators"): samples/s through each method
// and through all six together on one 3-D segment of N = 870 samples (1.7 s at 512 Hz: a Table 2
// stroke with LS-profile noise), plus the per-segment noise prediction and the OFI search.
#include <algorithm>
#include <benchmark/benchmark.h>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "core/estimate/noise.hpp"
#include "core/estimate/ofi_search.hpp"

namespace {

using namespace gaitd::core;

constexpr std::size_t kSamples = 870;
constexpr double kFs = 512.0;

std::vector<Vec3> segment() {
  std::vector<Vec3> a(kSamples);
  std::mt19937_64 rng(42);
  std::normal_distribution<double> noise(0.0, 45e-6 * kStandardGravity * std::sqrt(std::numbers::pi * 200.0 / 2.0));
  const double v = 0.40 / 1.5, ramp = 0.1, pulse = v / ramp;
  for (std::size_t k = 0; k < kSamples; ++k) {
    const double t = static_cast<double>(k) / kFs - 0.05;
    double z = 0.0;
    if (t >= 0.0 && t <= ramp) z = pulse * (1.0 - std::cos(2.0 * std::numbers::pi * t / ramp));
    if (t >= 1.5 && t <= 1.5 + ramp) z = -pulse * (1.0 - std::cos(2.0 * std::numbers::pi * (t - 1.5) / ramp));
    a[k] = Vec3(0.1 * z + noise(rng), -0.05 * z + noise(rng), z + noise(rng));
  }
  return a;
}

EstimatorParams params() {
  EstimatorParams p;
  p.fs = kFs;
  p.rest_window = 26;  // 0.05 s margins
  p.ofi_fc = 0.05;     // L = 10 240 padding samples
  return p;
}

void BM_Estimate(benchmark::State& state) {
  const auto method = static_cast<Method>(state.range(0));
  const std::vector<Vec3> a = segment();
  const EstimatorParams p = params();
  EstimatorWorkspace ws(kSamples);
  for (auto _ : state) {
    auto r = estimate(method, a, p, ws);
    benchmark::DoNotOptimize(r);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kSamples));
  state.SetLabel(std::string(method_name(method)));
}
BENCHMARK(BM_Estimate)->DenseRange(0, kMethodCount - 1);

void BM_EstimateAllSix(benchmark::State& state) {
  const std::vector<Vec3> a = segment();
  const EstimatorParams p = params();
  EstimatorWorkspace ws(kSamples);
  for (auto _ : state) {
    for (Method m : kAllMethods) {
      auto r = estimate(m, a, p, ws);
      benchmark::DoNotOptimize(r);
    }
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kSamples));
}
BENCHMARK(BM_EstimateAllSix);

void BM_EstimateAllSixWithProfile(benchmark::State& state) {
  const std::vector<Vec3> a = segment();
  const EstimatorParams p = params();
  EstimatorWorkspace ws(kSamples);
  std::vector<Vec3> profile(kSamples);
  for (auto _ : state) {
    for (Method m : kAllMethods) {
      auto r = estimate(m, a, p, ws, profile);
      benchmark::DoNotOptimize(r);
    }
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kSamples));
}
BENCHMARK(BM_EstimateAllSixWithProfile);

// What the pipeline adds per segment: a cached weight lookup and the rotated noise, every method.
void BM_NoiseAllSixCached(benchmark::State& state) {
  const EstimatorParams p = params();
  NoiseWeightCache cache;
  const Vec3 w(0.1, 0.2, 0.97), sigma(0.004, 0.004, 0.005), phi(0.08, 0.08, 0.08);
  for (auto _ : state) {
    for (Method m : kAllMethods) {
      auto c = cache.weights(m, kSamples, p, true);
      benchmark::DoNotOptimize(predicted_noise_rotated(*c, w, sigma, phi));
    }
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kSamples));
}
BENCHMARK(BM_NoiseAllSixCached);

// A cache miss: the adjoint weights of every method (new N each segment).
void BM_WeightsAllSix(benchmark::State& state) {
  const EstimatorParams p = params();
  std::vector<double> c(kSamples);
  for (auto _ : state) {
    for (Method m : kAllMethods) benchmark::DoNotOptimize(method_weights(m, kSamples, p, true, c));
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kSamples));
}
BENCHMARK(BM_WeightsAllSix);

// Once per stream: the 64-candidate cut-off search on the calibration segment.
void BM_OfiSearch(benchmark::State& state) {
  const std::vector<Vec3> a = segment();
  EstimatorWorkspace ws(kSamples);
  const double sigma = 45e-6 * kStandardGravity * std::sqrt(std::numbers::pi * 200.0 / 2.0);
  const double phi = std::exp(-2.0 * std::numbers::pi * 200.0 / kFs);
  for (auto _ : state) {
    auto r = ofi_search(a, kFs, Axis::kZ, 26, OfiConfig{}, sigma, phi, ws);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_OfiSearch)->Unit(benchmark::kMicrosecond);

// The search's worst case: motion that never stops, so every candidate up to the cap is tried.
void BM_OfiSearchNoClosure(benchmark::State& state) {
  std::vector<Vec3> a = segment();
  for (std::size_t k = kSamples / 2; k < kSamples; ++k) a[k].z() = std::max(a[k].z(), 0.0);
  EstimatorWorkspace ws(kSamples);
  for (auto _ : state) {
    auto r = ofi_search(a, kFs, Axis::kZ, 26, OfiConfig{}, 0.0, 0.0, ws);
    if (!r || r->closed) state.SkipWithError("expected a search that does not close");
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_OfiSearchNoClosure)->Unit(benchmark::kMicrosecond);

}  // namespace
