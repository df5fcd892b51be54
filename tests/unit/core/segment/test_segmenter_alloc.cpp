// push() never allocates: global operator new is counted (this executable only) while the real
// chain's samples go through a segmenter in every mode, including marks, closes, discards,
// too-long segments and a device loss.
#include <gtest/gtest.h>

#include "core/segment/segmenter.hpp"
#include "tests/support/counting_new.hpp"
#include "tests/unit/core/segment/chain.hpp"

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
    const auto before = gaitd::test::allocation_count();
    for (std::size_t k = 0; k < chain.samples.size(); ++k) {
      if (k % 1500 == 0) seg.mark(chain.samples[k].t);
      MotionSample s = chain.samples[k];
      if (k % 5000 == 17) s.lost_before = 2;
      if (k % 7001 == 5) s.acc.x() = std::nan("");
      ++events[static_cast<int>(seg.push(s))];
      if (k == chain.samples.size() / 2) ++events[static_cast<int>(seg.flush_lost())];
    }
    const auto after = gaitd::test::allocation_count();
    EXPECT_EQ(after - before, 0u) << "mode " << static_cast<int>(mode);
    EXPECT_GT(events[static_cast<int>(SegmentEvent::kClosed)], 10);
    EXPECT_GT(events[static_cast<int>(SegmentEvent::kOpened)], 10);
  }
  // The counter works: a vector allocates.
  const auto before = gaitd::test::allocation_count();
  std::vector<int> v(10);
  EXPECT_GT(gaitd::test::allocation_count() - before, 0u);
}

}  // namespace
}  // namespace gaitd::core
