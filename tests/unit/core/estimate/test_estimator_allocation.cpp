// No heap allocation in estimate() once the workspace is reserved, nor in a cached weight lookup
// (the pipeline calls both on its hot path). A counting global operator new proves it.
#include <cstddef>
#include <gtest/gtest.h>
#include <vector>

#include "core/estimate/noise.hpp"
#include "core/estimate/ofi_search.hpp"
#include "test_support.hpp"
#include "tests/support/counting_new.hpp"

namespace gaitd::core {
namespace {

std::size_t allocations() {
  return gaitd::test::allocation_count();
}

TEST(EstimatorAllocation, CountingOperatorNewSeesAllocations) {
  const std::size_t before = allocations();
  std::vector<double> v(100, 1.0);
  volatile double sink = v[7];
  (void)sink;
  EXPECT_GE(allocations() - before, 1u);  // the counter works, so a zero below means something
}

TEST(EstimatorAllocation, EstimateDoesNotAllocateOnceReserved) {
  test::Stroke stroke;
  const std::vector<Vec3> a = stroke.acceleration(0.2, 0.4);
  std::vector<Vec3> profile(a.size());
  EstimatorParams p;
  p.fs = stroke.fs;
  p.rest_window = stroke.margin_samples();
  p.ofi_fc = 0.05;
  EstimatorWorkspace ws(4096);
  const std::size_t before = allocations();
  for (int round = 0; round < 3; ++round) {
    for (Method m : kAllMethods) {
      // Different lengths and cut-offs: the OFI caches are refilled in place.
      p.ofi_fc = round == 1 ? 0.2 : 0.05;
      auto r = estimate(m, std::span(a).first(a.size() - static_cast<std::size_t>(round)), p, ws);
      ASSERT_TRUE(r && r->finite);
      auto q = estimate(m, a, p, ws, profile);
      ASSERT_TRUE(q && q->finite);
    }
  }
  EXPECT_EQ(allocations() - before, 0u);
}

TEST(EstimatorAllocation, OfiSearchDoesNotAllocate) {
  test::Stroke stroke;
  const std::vector<Vec3> a = stroke.acceleration();
  EstimatorWorkspace ws(a.size());
  const std::size_t before = allocations();
  auto r = ofi_search(a, stroke.fs, Axis::kZ, stroke.margin_samples(), OfiConfig{}, 0.001, 0.5, ws);
  ASSERT_TRUE(r);
  EXPECT_EQ(allocations() - before, 0u);
}

TEST(EstimatorAllocation, CachedWeightLookupDoesNotAllocate) {
  NoiseWeightCache cache(16);
  EstimatorParams p;
  p.fs = 512.0;
  p.rest_window = 26;
  p.ofi_fc = 0.05;
  for (Method m : kAllMethods) ASSERT_TRUE(cache.weights(m, 871, p, true));
  const std::size_t before = allocations();
  for (int round = 0; round < 3; ++round) {
    for (Method m : kAllMethods) {
      auto c = cache.weights(m, 871, p, true);
      ASSERT_TRUE(c);
      EXPECT_EQ(c->size(), 871u);
    }
  }
  EXPECT_EQ(allocations() - before, 0u);
}

}  // namespace
}  // namespace gaitd::core
