#pragma once
// The real acquisition chain for tests: simulator → device counts → intrinsic calibration →
// orientation calibration on the first rest second → motion acceleration, as the pipeline does it
// (core/pipeline). Used by the segmentation and paper-reproduction tests.
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/calibration/intrinsic.hpp"
#include "core/calibration/orientation.hpp"
#include "core/config.hpp"
#include "core/segment/segmenter.hpp"
#include "core/sim/sensor_model.hpp"

namespace gaitd::test {

using core::Mat3;
using core::Vec3;

// The count formats the devices use (shimmer3.md §5.3): Shimmer3 LN accelerometer (12-bit ADC),
// LSM303DLHC at ±8 g (12 bits left-justified in 16), Xsens floats in m/s² (identity).
inline core::sim::CountFormat device_format(const std::string& profile) {
  core::sim::CountFormat f;
  if (profile.rfind("ls", 0) == 0) {
    f.calibration.offset = Vec3::Constant(2047);
    f.calibration.sensitivity = Vec3::Constant(83);
    f.calibration.alignment << 0, -1, 0, -1, 0, 0, 0, 0, -1;
    f.min = 0;
    f.max = 4095;
  } else if (profile.rfind("wr", 0) == 0) {
    f.calibration.sensitivity = Vec3::Constant(408);
    f.calibration.alignment << -1, 0, 0, 0, 1, 0, 0, 0, -1;
    f.step = 16;
  }
  return f;
}

struct Chain {
  core::sim::SensorProfile profile;
  core::sim::Scenario scenario;
  core::OrientationResult orientation;
  double fs = 0.0;
  double sigma = 0.0;                       // segmentation σ: max per-axis rest σ, floored as the pipeline does
  std::vector<core::MotionSample> samples;  // from t = 0, calibration window included
  std::vector<double> true_z;               // ground-truth vertical position per sample
};

struct ChainOptions {
  std::string profile = "ls";
  std::string scenario = "paper:exp1";
  Mat3 mounting = Mat3::Identity();
  std::uint64_t seed = 1;
  double duration = 0.0;  // 0 = one scenario period
  bool repeat = false;    // loop the scenario (Scenario::repeat)
  double calib_window_s = 1.0;
  double rest_sigma = core::SegmentationConfig{}.rest_sigma;
  double saturation_fraction = core::PipelineConfig{}.saturation_fraction;
};

inline Chain run_chain(const ChainOptions& opt) {
  auto profile = core::sim::sensor_profile(opt.profile);
  auto scenario = core::sim::Scenario::parse(opt.scenario, opt.seed);
  if (!profile || !scenario) throw std::runtime_error("bad chain options");
  scenario->repeat(opt.repeat);
  Chain chain{*profile, *scenario, {}, profile->info.rate_hz, 0.0, {}, {}};
  const core::sim::CountFormat format = device_format(opt.profile);
  core::sim::SensorSimulator sim(*profile, *scenario, opt.mounting, opt.seed * 7919 + 13, format);
  auto intrinsic = core::IntrinsicCalibrator::create(format.calibration);
  if (!intrinsic) throw std::runtime_error(intrinsic.error().message);
  const bool si = format.calibration.offset == Vec3::Zero() && format.calibration.sensitivity == Vec3::Ones();
  const double duration = opt.duration > 0.0 ? opt.duration : scenario->period();
  const auto n = static_cast<std::size_t>(std::llround(duration * chain.fs));
  const auto window = static_cast<std::size_t>(std::llround(opt.calib_window_s * chain.fs));
  std::vector<core::CalibratedSample> calibrated(n);
  for (std::size_t k = 0; k < n; ++k) {
    const core::sim::SimulatedSample s = sim.next();
    core::CalibratedSample& c = calibrated[k];
    c.t = s.t;
    c.acc = si ? s.quantised : (*intrinsic)(s.counts);
    c.mag = s.mag;
    c.gyro = s.gyro;
    c.flags = core::kMagValid | core::kGyroValid;
    chain.true_z.push_back(s.true_pos.z());
  }
  // The same rest limit as the pipeline: rest_sigma datasheet σ either side of the mean.
  const double sd = profile->info.datasheet_sigma();
  const double limit = std::max({2.0 * opt.rest_sigma * sd, 4.0 * profile->info.resolution, 0.02});
  auto orientation = core::calibrate_orientation(std::span(calibrated).first(window), limit);
  if (!orientation) throw std::runtime_error(orientation.error().message);
  chain.orientation = *orientation;
  const double floor = std::max(profile->info.resolution / std::sqrt(12.0), 1e-4);
  chain.sigma = std::max(orientation->rest.sigma.maxCoeff(), floor);
  const double saturation = (1.0 - opt.saturation_fraction) * profile->info.range;
  chain.samples.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    core::MotionSample& m = chain.samples[k];
    m.t = calibrated[k].t;
    m.acc = core::motion_acceleration(*orientation, calibrated[k].acc);
    m.saturated = calibrated[k].acc.cwiseAbs().maxCoeff() >= saturation;
  }
  return chain;
}

struct SegmentRecord {
  double t_start = 0.0, t_end = 0.0, opened_at = 0.0;
  std::uint32_t quality = 0;
  std::size_t samples = 0, rest_window = 0;
  std::uint32_t lost = 0;
  std::vector<Vec3> acc;
};

struct SegmentationRun {
  std::vector<SegmentRecord> closed;
  int opened = 0, discarded = 0;
};

// Pushes samples [from, end) through a segmenter, recording every closed segment.
inline SegmentationRun segment_all(core::Segmenter& seg, const std::vector<core::MotionSample>& samples,
                                   std::size_t from = 0, bool keep_acc = false) {
  SegmentationRun run;
  double opened_at = 0.0;
  for (std::size_t k = from; k < samples.size(); ++k) {
    switch (seg.push(samples[k])) {
      case core::SegmentEvent::kOpened:
        ++run.opened;
        opened_at = seg.opened_at();
        break;
      case core::SegmentEvent::kClosed: {
        const core::ClosedSegment& c = seg.closed();
        SegmentRecord r{c.t_start, c.t_end, opened_at, c.quality, c.acc.size(), c.rest_window, c.lost_samples, {}};
        if (keep_acc) r.acc.assign(c.acc.begin(), c.acc.end());
        run.closed.push_back(std::move(r));
        break;
      }
      case core::SegmentEvent::kDiscarded:
        ++run.discarded;
        break;
      case core::SegmentEvent::kNone:
        break;
    }
  }
  return run;
}

}  // namespace gaitd::test
