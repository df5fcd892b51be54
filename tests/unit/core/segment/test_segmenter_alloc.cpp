// push() never allocates: global operator new is counted (this executable only) while the real
// chain's samples go through a segmenter in every mode, including marks, closes, discards,
// too-long segments and a device loss.
#include <atomic>
#include <cstdlib>
#include <gtest/gtest.h>
#include <new>

#include "core/segment/segmenter.hpp"
#include "tests/unit/core/segment/chain.hpp"

namespace {
std::atomic<long> g_allocations{0};
// Not inlined: GCC would otherwise see free() applied to what it knows as operator new's result
// and warn (-Wmismatched-new-delete), though this pair allocates with malloc itself.
[[gnu::noinline]] void release(void* p) noexcept { std::free(p); }
}  // namespace

void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  return operator new(size);
}
void operator delete(void* p) noexcept {
  release(p);
}
void operator delete[](void* p) noexcept {
  release(p);
}
void operator delete(void* p, std::size_t) noexcept {
  release(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  release(p);
}

namespace gaitd::core {
namespace {

TEST(SegmenterAllocations, PushNeverAllocates) {
  test::ChainOptions opt;
  opt.profile = "ls";
  opt.scenario = "paper";
  const test::Chain chain = test::run_chain(opt);
  for (const SegmentationMode mode : {SegmentationMode::kMotion, SegmentationMode::kFixed, SegmentationMode::kMarks}) {
    SegmentationConfig config;
    config.mode = mode;
    config.max_segment_s = 3.0;  // Experiments 1 and 5 run into too_long
    config.window_s = 0.7;
    Segmenter seg(config, std::nullopt, chain.fs, chain.sigma);
    int events[4] = {};
    const long before = g_allocations.load();
    for (std::size_t k = 0; k < chain.samples.size(); ++k) {
      if (k % 1500 == 0) seg.mark(chain.samples[k].t);
      MotionSample s = chain.samples[k];
      if (k % 5000 == 17) s.lost_before = 2;
      if (k % 7001 == 5) s.acc.x() = std::nan("");
      ++events[static_cast<int>(seg.push(s))];
      if (k == chain.samples.size() / 2) ++events[static_cast<int>(seg.flush_lost())];
    }
    const long after = g_allocations.load();
    EXPECT_EQ(after - before, 0) << "mode " << static_cast<int>(mode);
    EXPECT_GT(events[static_cast<int>(SegmentEvent::kClosed)], 10);
    EXPECT_GT(events[static_cast<int>(SegmentEvent::kOpened)], 10);
  }
  // The counter works: a vector allocates.
  const long before = g_allocations.load();
  std::vector<int> v(10);
  EXPECT_GT(g_allocations.load() - before, 0);
}

}  // namespace
}  // namespace gaitd::core
