// Still detection (SHOE) and gait segmentation on synthetic inputs (core/segment).
#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <random>
#include <vector>

#include "core/result.hpp"
#include "core/segment/gait_segmenter.hpp"
#include "core/segment/still_detector.hpp"

namespace gaitd::core {
namespace {

TEST(StillDetector, RestStatisticIsAboutTheDegreesOfFreedom) {
  // At rest with the noise it is normalised by, T ≈ 3 (acc, less the mean's direction) + 3 (gyro).
  StillDetector d(21);
  d.set_noise(0.01, 0.002);
  d.set_gravity(9.81);
  std::mt19937 rng(3);
  std::normal_distribution<double> n;
  double sum = 0.0;
  int count = 0;
  for (int k = 0; k < 20000; ++k) {
    const Vec3 f = Vec3(0, 0, 9.81) + 0.01 * Vec3(n(rng), n(rng), n(rng));
    const Vec3 w = 0.002 * Vec3(n(rng), n(rng), n(rng));
    if (auto t = d.push(f, w, true)) {
      sum += *t;
      ++count;
    }
  }
  EXPECT_EQ(count, 20000 - 20);
  EXPECT_NEAR(sum / count, 6.0, 0.3);
}

TEST(StillDetector, RotationAndAccelerationAreNotStill) {
  StillDetector d(5);
  d.set_noise(0.01, 0.00175);
  d.set_gravity(9.81);
  for (int k = 0; k < 10; ++k) d.push(Vec3(0, 0, 9.81), Vec3::Zero(), true);
  // A turn of 0.5 rad/s: far above γ = 3·10⁴ (0.3 rad/s).
  std::optional<double> t;
  for (int k = 0; k < 5; ++k) t = d.push(Vec3(0, 0, 9.81), Vec3(0, 0, 0.5), true);
  ASSERT_TRUE(t);
  EXPECT_GT(*t, 3e4);
  // The gyro bias is not rotation.
  d.set_bias(Vec3(0, 0, 0.5));
  for (int k = 0; k < 5; ++k) t = d.push(Vec3(0, 0, 9.81), Vec3(0, 0, 0.5), true);
  EXPECT_LT(*t, 1.0);
  // Without a gyro only the accelerometer speaks: a 2 m/s² swing is motion.
  StillDetector a(5);
  a.set_noise(0.01, 0.00175);
  for (int k = 0; k < 5; ++k) t = a.push(Vec3(0, 0, 9.81 + (k % 2 ? 2.0 : -2.0)), Vec3::Zero(), false);
  EXPECT_GT(*t, 3e4);
  // An even window is made odd; reset() starts over.
  StillDetector e(4);
  EXPECT_EQ(e.window(), 5u);
  EXPECT_EQ(e.delay(), 2u);
  e.reset();
  EXPECT_FALSE(e.push(Vec3(0, 0, 9.81), Vec3::Zero(), true));
}

// A walk of still flags at 100 Hz: stance `stance` samples, swing `swing` samples, `strides` times,
// then standing.
struct Walk {
  std::vector<GaitSample> samples;
  std::vector<std::uint64_t> mids;  // the middle of each stance
};
Walk walk(std::size_t stance, std::size_t swing, int strides, std::size_t standing) {
  Walk w;
  std::uint64_t index = 0;  // NOLINT
  auto add = [&](bool still, std::size_t n) {
    for (std::size_t k = 0; k < n; ++k, ++index) w.samples.push_back({index, index * 0.01, still, 0, false});
  };
  add(true, 50);  // standing at the start
  w.mids.push_back(49 - 25);
  for (int i = 0; i < strides; ++i) {
    add(false, swing);
    const std::uint64_t start = index;
    add(true, i + 1 == strides ? standing : stance);
    w.mids.push_back(start + (stance - 1) / 2);
  }
  add(false, 30);
  return w;
}

TEST(GaitSegmenter, OneStridePerStanceMidToMid) {
  GaitConfig config;  // min_stance 0.03 s, half stance ≤ 0.25 s, min swing 0.15 s
  GaitSegmenter g(config, 100.0);
  const Walk w = walk(15, 85, 6, 15);
  std::vector<ClosedSegment> closed;
  int opened = 0;
  for (const GaitSample& s : w.samples) {
    const SegmentEvent e = g.push(s);
    if (e == SegmentEvent::kOpened) ++opened;
    if (e == SegmentEvent::kClosed) {
      closed.push_back(g.closed());
      if (g.opened_pending()) ++opened;
    }
  }
  ASSERT_EQ(closed.size(), 6u);  // the first stance opens, each later one closes and opens
  EXPECT_EQ(opened, 7);
  // The first stride starts in the middle of the 0.5 s of standing at the start.
  EXPECT_EQ(closed[0].first_index, 24u);
  EXPECT_EQ(closed[0].samples, 119u);
  EXPECT_EQ(closed[0].context.before, 24u);
  for (std::size_t i = 1; i < closed.size(); ++i) {
    const ClosedSegment& c = closed[i];
    // Mid-stance to mid-stance: 15 + 85 samples apart.
    EXPECT_EQ(c.samples, 101u) << i;
    EXPECT_EQ(c.quality, 0u);
    EXPECT_EQ(c.rest_window, 8u);  // the shorter half stance, middle sample included
    EXPECT_EQ(c.context.before, 7u);
    EXPECT_EQ(c.context.after, 7u);
  }
  EXPECT_EQ(closed[1].first_index, closed[0].first_index + 118);
  EXPECT_EQ(closed[2].first_index, closed[1].first_index + 100);
}

TEST(GaitSegmenter, StandingClosesTheStrideAndEndsTheBout) {
  GaitConfig config;
  GaitSegmenter g(config, 100.0);
  const Walk w = walk(15, 85, 3, 400);  // 4 s of standing after the last stride
  int closed = 0, bouts = 0;
  std::uint64_t closed_at = 0;
  for (const GaitSample& s : w.samples) {
    if (g.push(s) == SegmentEvent::kClosed) {
      ++closed;
      closed_at = s.index;
    }
    if (g.bout_ended()) ++bouts;
  }
  EXPECT_EQ(closed, 3);
  EXPECT_EQ(bouts, 1);
  // The last stride closed 0.25 s into the standing, without waiting for its end.
  EXPECT_LT(closed_at, w.samples.back().index - 300);
}

TEST(GaitSegmenter, BlipsDoNotSplitAStanceAndMissedStancesAreTooLong) {
  GaitConfig config;
  GaitSegmenter g(config, 100.0);
  std::vector<std::uint32_t> quality;
  std::uint64_t index = 0;
  auto add = [&](bool still, std::size_t n) {
    for (std::size_t k = 0; k < n; ++k, ++index)
      if (g.push({index, index * 0.01, still, 0, false}) == SegmentEvent::kClosed) quality.push_back(g.closed().quality);
  };
  add(true, 40);
  add(false, 80);
  add(true, 10);
  add(false, 3);  // a blip inside the stance
  add(true, 10);
  add(false, 80);
  add(true, 20);
  add(false, 300);  // no stance for 3 s: longer than max_stride_s
  add(true, 20);
  add(false, 50);
  ASSERT_EQ(quality.size(), 3u);
  EXPECT_EQ(quality[0], 0u);
  EXPECT_EQ(quality[1], 0u);
  EXPECT_EQ(quality[2], kQualityTooLong);
}

// ending() says on an earlier sample what each stance's close will be (StreamPipeline computes the
// stride then): strides, a blip inside a stance, standing (the standing close), a core inside a stance.
TEST(GaitSegmenter, EndingForetellsEachStanceClose) {
  GaitConfig config;
  GaitSegmenter g(config, 100.0);
  std::uint64_t index = 0;
  std::optional<ClosedSegment> foretold;
  std::uint64_t foretold_at = 0;
  int closes = 0;
  auto add = [&](bool still, std::size_t n, bool core = false) {
    for (std::size_t k = 0; k < n; ++k, ++index) {
      GaitSample s{index, index * 0.01, still, core, 0, false};
      if (g.push(s) == SegmentEvent::kClosed) {
        ++closes;
        SCOPED_TRACE(testing::Message() << "close at sample " << index);
        ASSERT_TRUE(foretold.has_value());
        EXPECT_LT(foretold_at, index);
        const ClosedSegment& c = g.closed();
        EXPECT_EQ(foretold->first_index, c.first_index);
        EXPECT_EQ(foretold->samples, c.samples);
        EXPECT_EQ(foretold->t_start, c.t_start);
        EXPECT_EQ(foretold->t_end, c.t_end);
        EXPECT_EQ(foretold->rest_window, c.rest_window);
        EXPECT_EQ(foretold->context.before, c.context.before);
        EXPECT_EQ(foretold->context.after, c.context.after);
        EXPECT_EQ(foretold->quality, c.quality);
        foretold.reset();
      } else if (auto e = g.ending()) {
        foretold = e;
        foretold_at = index;
      }
    }
  };
  add(true, 40);
  add(false, 80);
  add(true, 12);
  add(false, 3);  // a blip: the stance goes on, the close moves
  add(true, 12);
  add(false, 80);
  add(true, 5);
  add(true, 10, true);  // the stance's core: the stride ends in it
  add(true, 5);
  add(false, 80);
  add(true, 400);  // standing: the stride closes 0.25 s into it
  add(false, 50);
  EXPECT_EQ(closes, 3);
  EXPECT_FALSE(g.ending().has_value());
}

TEST(GaitSegmenter, ALostDeviceClosesTheStride) {
  GaitSegmenter g(GaitConfig{}, 100.0);
  std::uint64_t index = 0;
  for (int k = 0; k < 30; ++k, ++index) g.push({index, 0.01 * index, true, 0, false});
  for (int k = 0; k < 40; ++k, ++index) g.push({index, 0.01 * index, false, 0, false});
  ASSERT_TRUE(g.in_segment());
  EXPECT_EQ(g.flush_lost(), SegmentEvent::kClosed);
  EXPECT_EQ(g.closed().quality, kQualityDeviceLost);
  EXPECT_TRUE(g.bout_ended());
  // Unusable rates make it inert.
  GaitSegmenter bad(GaitConfig{}, 0.0);
  EXPECT_EQ(bad.push({0, 0.0, true, 0, false}), SegmentEvent::kNone);
}

}  // namespace
}  // namespace gaitd::core
