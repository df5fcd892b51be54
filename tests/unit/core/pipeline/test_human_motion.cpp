// Issue 12's targets on the project's own simulator (core/sim), through StreamPipeline with an
// MTi-class IMU (accelerometer, gyro, magnetometer):
// - rotating strokes (pitch or roll up to 60° and back, a permanent 20° tilt per stroke, a 90° turn
//   per stroke): one segment per stroke, the displacement vector of MSI, OFI and DDI within 1 % of the
//   stroke length (RMS);
// - foot-mounted walking at 100–400 Hz with turns: one segment per stride, none spurious; stride
//   length RMS error ≤ 2 %; turning angle within 3°.
// Several seeds each: a bound holds over seeds, not the one it was tuned on.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include "core/pipeline/stream_pipeline.hpp"
#include "core/sim/sensor_model.hpp"
#include "tests/unit/core/pipeline/pipeline_fixture.hpp"

using namespace gaitd;
using namespace gaitd::core;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

using Collect = test::CollectResults;

struct Simulated {
  StreamInfo info;
  std::vector<RawSample> samples;
  std::vector<sim::Stroke> strokes;
};

// One period of `spec` (plus `tail` s of rest) from an `mti`-profile IMU at fs.
Simulated simulate(const std::string& spec, double fs, std::uint64_t seed, double tail = 2.0,
                   const std::string& profile_id = "mti") {
  const auto scenario = *sim::Scenario::parse(spec, seed);
  test::ImuStream imu = test::simulate_imu(scenario, fs, seed, scenario.period() + tail, profile_id);
  return {std::move(imu.info), std::move(imu.samples), scenario.strokes()};
}

Collect run(const Simulated& sim, const PipelineConfig& config, bool compute_ahead = true,
            std::uint64_t* computed_ahead = nullptr) {
  auto pipeline = std::move(StreamPipeline::create(0, sim.info, config).value());
  pipeline->set_compute_ahead(compute_ahead);
  Collect sink;
  for (const RawSample& s : sim.samples) pipeline->process_sample(s, sink);
  if (computed_ahead != nullptr) *computed_ahead = pipeline->counters().computed_ahead;
  return sink;
}

// The segment whose span holds the middle of the stroke's motion, or nullptr.
const SegmentResult* covering(const std::vector<SegmentResult>& results, const sim::Stroke& stroke) {
  const double mid = 0.5 * (stroke.t_start + stroke.t_end);
  for (const SegmentResult& r : results)
    if (r.t_start <= mid && r.t_end >= mid) return &r;
  return nullptr;
}

// gaitd's global x is magnetic north as the magnetometer saw it at the calibration, whose heading error
// (the accelerometer's tilt error times tan(dip), plus its own) is not the displacement method's: the
// frames are aligned by the one heading that best fits all strokes (the same rotation for the whole run).
double best_heading(const std::vector<SegmentResult>& results, const std::vector<sim::Stroke>& strokes) {
  double c = 0.0, s = 0.0;
  for (const sim::Stroke& stroke : strokes) {
    const SegmentResult* r = covering(results, stroke);
    if (r == nullptr) continue;
    const Vec3& e = r->estimates[static_cast<std::size_t>(Method::kMsi)].vector;
    const Vec3& d = stroke.displacement;
    c += e.x() * d.x() + e.y() * d.y();
    s += e.x() * d.y() - e.y() * d.x();
  }
  return std::atan2(s, c);
}

TEST(HumanMotion, RotatingStrokesOneSegmentEachWithinOnePercent) {
  for (const char* spec : {"strokes:rotate", "strokes:tilt", "strokes:turn", "strokes:rotate:tilt:turn"}) {
    for (double fs : {200.0, 400.0}) {
      for (std::uint64_t seed : {1u, 2u, 3u}) {
        SCOPED_TRACE(testing::Message() << spec << " at " << fs << " Hz, seed " << seed);
        const Simulated sim = simulate(spec, fs, seed);
        const Collect out = run(sim, PipelineConfig{});
        ASSERT_EQ(out.results.size(), sim.strokes.size());
        const double heading = best_heading(out.results, sim.strokes);
        EXPECT_LT(std::abs(heading), 1.5 * kDeg) << "the magnetometer's heading";
        const Eigen::AngleAxisd align(heading, Vec3::UnitZ());
        for (Method m : {Method::kMsi, Method::kOfi, Method::kDdi}) {
          double sum2 = 0.0;
          int n = 0;
          for (const sim::Stroke& stroke : sim.strokes) {
            const SegmentResult* r = covering(out.results, stroke);
            ASSERT_NE(r, nullptr) << "stroke at " << stroke.t_start << " s";
            EXPECT_TRUE(r->valid) << "segment " << r->segment << ", quality flags 0x" << std::hex << r->quality;
            const MethodEstimate& e = r->estimates[static_cast<std::size_t>(m)];
            if (!e.present) continue;  // OFI: its calibration segment
            sum2 += (align * e.vector - stroke.displacement).squaredNorm();
            ++n;
          }
          const double rms = std::sqrt(sum2 / n);
          EXPECT_LT(rms, 0.01 * 0.4) << method_name(m);
          std::printf("%-26s %3.0f Hz seed %llu %s: vector RMS %.2f mm\n", spec, fs,
                      static_cast<unsigned long long>(seed), std::string(method_name(m)).c_str(), rms * 1e3);
        }
      }
    }
  }
}

TEST(HumanMotion, FootWalkingOneSegmentPerStride) {
  PipelineConfig config;
  config.segmentation.mode = SegmentationMode::kGait;
  config.axis = Axis::kTravel;
  for (double fs : {100.0, 200.0, 400.0}) {
    for (std::uint64_t seed : {1u, 2u, 3u}) {
      SCOPED_TRACE(testing::Message() << "walk:foot at " << fs << " Hz, seed " << seed);
      const Simulated sim = simulate("walk:foot", fs, seed, 4.0);
      const Collect out = run(sim, config);
      EXPECT_EQ(out.results.size(), sim.strokes.size()) << "segments";
      double len2 = 0.0, worst_turn = 0.0, vertical_sum = 0.0, vertical2 = 0.0, worst_vertical = 0.0;
      int n = 0;
      for (const sim::Stroke& stroke : sim.strokes) {
        const SegmentResult* r = covering(out.results, stroke);
        ASSERT_NE(r, nullptr) << "stride at " << stroke.t_start << " s";
        ASSERT_TRUE(r->stride.present);
        const double rel = (r->stride.length - stroke.distance) / stroke.distance;
        len2 += rel * rel;
        const double dz = r->stride.vertical - stroke.displacement.z();
        vertical_sum += dz;
        vertical2 += dz * dz;
        worst_vertical = std::max(worst_vertical, std::abs(dz));
        worst_turn = std::max(worst_turn, std::abs(std::remainder(r->stride.turn - stroke.heading_change, 2 * std::numbers::pi)));
        ++n;
      }
      const double rms = std::sqrt(len2 / n);
      EXPECT_LE(rms, 0.02);
      EXPECT_LE(worst_turn, 3 * kDeg);
      // Level ground: every heel strike clips the ±16 g accelerometer (impact_clipped); its lost velocity
      // put back at the clipped samples, the vertical stays within centimetres (spread over the stride
      // as MSI does, it was +2.7 cm on average and up to +7 cm).
      const double vertical_mean = vertical_sum / n, vertical_rms = std::sqrt(vertical2 / n);
      EXPECT_LE(std::abs(vertical_mean), 0.012);
      EXPECT_LE(vertical_rms, 0.015);
      EXPECT_LE(worst_vertical, 0.045);
      EXPECT_EQ(out.bouts.size(), 3u);
      std::printf("walk:foot %3.0f Hz seed %llu: %zu strides for %zu, length RMS %.2f %%, worst turn %.2f°, "
                  "vertical mean %+.1f mm RMS %.1f mm worst %.1f mm, %zu valid\n",
                  fs, static_cast<unsigned long long>(seed), out.results.size(), sim.strokes.size(), rms * 100,
                  worst_turn / kDeg, vertical_mean * 1e3, vertical_rms * 1e3, worst_vertical * 1e3,
                  static_cast<std::size_t>(std::count_if(out.results.begin(), out.results.end(),
                                                         [](const SegmentResult& r) { return r.valid; })));
    }
  }
}

// A stride's results are computed on the first sample after its stance that knows the stride's shape
// and published by the closing sample (StreamPipeline::prepare_stride()): they must be exactly those
// the closing sample computes itself — on both attitude paths, with the gyro bias, the accelerometer
// bias and the attitude's correction carried from stride to stride.
TEST(HumanMotion, StridesComputedAheadAreTheClosingSamplesOwn) {
  for (const AttitudeSource source : {AttitudeSource::kAuto, AttitudeSource::kAccelerometer}) {
    PipelineConfig config;
    config.segmentation.mode = SegmentationMode::kGait;
    config.axis = Axis::kTravel;
    config.attitude.source = source;
    for (double fs : {100.0, 200.0, 400.0}) {
      for (std::uint64_t seed : {1u, 2u}) {
        SCOPED_TRACE(testing::Message() << "walk:foot at " << fs << " Hz, seed " << seed
                                        << (source == AttitudeSource::kAuto ? ", gyro" : ", accelerometer only"));
        const Simulated sim = simulate("walk:foot", fs, seed, 4.0);
        std::uint64_t ahead = 0;
        const Collect with = run(sim, config, true, &ahead);
        const Collect without = run(sim, config, false);
        ASSERT_GE(with.results.size(), sim.strokes.size() / 2);
        // Every close but the one that searched OFI's cut-off (the stream's first trustworthy stride; on
        // the accelerometer-only path, whose strides are flagged, none does).
        EXPECT_GE(ahead + 1, with.results.size());
        ASSERT_EQ(with.results.size(), without.results.size());
        for (std::size_t i = 0; i < with.results.size(); ++i)
          EXPECT_TRUE(with.results[i] == without.results[i]) << "stride " << with.results[i].segment;
        EXPECT_TRUE(with.bouts == without.bouts);
        EXPECT_EQ(with.discarded, without.discarded);
        std::printf("%zu strides, %llu computed ahead, %zu bouts\n", with.results.size(),
                    static_cast<unsigned long long>(ahead), with.bouts.size());
      }
    }
  }
}

}  // namespace
