#include "core/pipeline/stream_pipeline.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <span>

#include "core/estimate/ofi_search.hpp"

namespace gaitd::core {
namespace {

constexpr double kDegree = std::numbers::pi / 180.0;
// A calibration window whose measured noise exceeds the datasheet's by more than this is motion, not a
// noisy sensor at rest: real sensors are several times noisier than their datasheet (HUMAN_MOTION §2),
// a person or a robot in motion is tens of times above it (walking: σ ≈ 1–3 m/s², 100× an MTi's).
constexpr double kNoiseFactor = 10.0;
// A rest window's gyro noise above this (rad/s, ≈ 3 °/s) is a sensor that turns, whatever its datasheet.
constexpr double kMaxRestGyroSigma = 0.05;
// Floor of the measured gyro rest noise used in the still tests (rad/s): a quantised or filtered gyro can
// read constant at rest, and a zero σ would make every LSB a rotation.
constexpr double kMinGyroSigma = 1e-4;
// Longest time step the attitude integrates over (s): beyond it the rate is not known in between.
constexpr double kMaxGyroStep = 1.0;
// A turn beyond this (rad) since the attitude was last levelled lets a still gyro with a constant specific
// force level it again inside a segment: an accelerometer bias levelled into the tilt at one rest shows
// up rotated after the turn (2·sin(θ/2)·|b_h|, 0.04 m/s² for 90° and a 0.02 m/s² MTi bias per axis), above
// the still threshold of a quiet sensor, and the segment would never see its end rest.
constexpr double kRelevelTurn = 10.0 * kDegree;

// A rest window whose specific force drifts rather than scatters is motion, even under kNoiseFactor: the
// end of a robot's stroke or a slowly starting movement (a capture started mid-motion). Drift = a
// quadratic in time explains more than kMaxTrendShare of an axis's variance, and its own spread exceeds
// kMinTrendFactor × the noise floor. Noise, white or band-limited, over ≥ 0.5 s leaves a few per cent to
// the quadratic; a standing person's sway of a few hundredths of m/s² stays under the spread test.
constexpr double kMaxTrendShare = 0.5;
constexpr double kMinTrendFactor = 3.0;

bool drifting(std::span<const CalibratedSample> window, double floor) {
  const std::size_t n = window.size();
  if (n < 8) return false;
  Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d moments = Eigen::Matrix3d::Zero();  // column per axis
  Vec3 sum = Vec3::Zero(), sq = Vec3::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const double u = 2.0 * static_cast<double>(i) / static_cast<double>(n - 1) - 1.0;
    const Vec3 phi(1.0, u, u * u - 1.0 / 3.0);
    normal += phi * phi.transpose();
    moments += phi * window[i].acc.transpose();
    sum += window[i].acc;
    sq += window[i].acc.cwiseProduct(window[i].acc);
  }
  const Eigen::Matrix3d coeffs = normal.ldlt().solve(moments);
  const auto count = static_cast<double>(n);
  for (int axis = 0; axis < 3; ++axis) {
    const double mean = sum[axis] / count;
    const double total = std::max(0.0, sq[axis] - count * mean * mean);
    // Explained sum of squares: what the slope and curvature terms add over the mean.
    const double explained = std::max(0.0, coeffs.col(axis).dot(moments.col(axis)) - count * mean * mean);
    if (explained > kMaxTrendShare * total && explained > count * std::pow(kMinTrendFactor * floor, 2.0))
      return true;
  }
  return false;
}

bool finite(const Vec3& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

std::size_t samples_for(double seconds, double fs) {
  return static_cast<std::size_t>(std::ceil(std::max(0.0, seconds) * fs));
}

// The published fields of a method's estimate; the distance is the component along the axis.
void take_estimate(MethodEstimate& out, const EstimateResult& est, Axis axis, const Vec3& travel) {
  out.present = true;
  out.finite = est.finite;
  out.vector = est.displacement;
  out.distance = along_axis(axis, travel, est.displacement);
}

// The unit horizontal direction of a displacement (x when it has none).
Vec3 travel_direction(const Vec3& d) {
  const double h = std::hypot(d.x(), d.y());
  return h > 0.0 && std::isfinite(h) ? Vec3(d.x() / h, d.y() / h, 0.0) : Vec3::UnitX();
}

}  // namespace

Expected<std::unique_ptr<StreamPipeline>> StreamPipeline::create(StreamId id, const StreamInfo& info,
                                                                 const PipelineConfig& config) {
  if (!(info.accel.rate_hz > 0.0) || !std::isfinite(info.accel.rate_hz))
    return make_error(Errc::kInvalidArgument, info.name + ": sampling rate must be positive");
  if (config.methods.empty()) return make_error(Errc::kInvalidArgument, "pipeline.methods: no method selected");
  auto acc = IntrinsicCalibrator::create(info.accel_cal);
  if (!acc) return make_error(acc.error().code, info.name + ": accelerometer calibration: " + acc.error().message);
  auto mag = IntrinsicCalibrator::create(info.mag_cal);
  if (!mag) return make_error(mag.error().code, info.name + ": magnetometer calibration: " + mag.error().message);
  auto gyro = IntrinsicCalibrator::create(info.gyro_cal);
  if (!gyro) return make_error(gyro.error().code, info.name + ": gyroscope calibration: " + gyro.error().message);
  return std::unique_ptr<StreamPipeline>(new StreamPipeline(id, info, config, *acc, *mag, *gyro));
}

StreamPipeline::StreamPipeline(StreamId id, const StreamInfo& info, const PipelineConfig& config,
                               IntrinsicCalibrator acc_cal, IntrinsicCalibrator mag_cal, IntrinsicCalibrator gyro_cal)
    : id_(id),
      info_(info),
      config_(config),
      fs_(info.accel.rate_hz),
      acc_cal_(acc_cal),
      mag_cal_(mag_cal),
      gyro_cal_(gyro_cal) {
  const auto window = std::max<std::size_t>(8, static_cast<std::size_t>(std::lround(config.calib_window_s * fs_)));
  window_.resize(window);
  window_linear_.resize(window);
  window_min_ = std::clamp<std::size_t>(static_cast<std::size_t>(std::lround(config.calib_min_window_s * fs_)), 8,
                                        window);
  // Longest segment: max_segment_s plus both margins (gait: max_stride_s), plus slack for rounding.
  const double longest_s = config.segmentation.mode == SegmentationMode::kGait
                               ? config.gait.max_stride_s
                               : config.segmentation.max_segment_s + 2 * config.segmentation.margin_s;
  const std::size_t max_samples = samples_for(longest_s, fs_) + 16;
  workspace_.reserve(max_samples);
  // The ring holds a longest segment with its rest context, and a calibration window re-fed after it.
  const double context_s = std::max(config.segmentation.rest_before_s + config.segmentation.rest_after_s,
                                    2.0 * config.gait.max_half_stance_s);
  const std::size_t ring =
      max_samples + samples_for(context_s + std::max(config.calib_window_s, config.still.window_s), fs_) + 64;
  ring_.resize(std::min<std::size_t>(ring, Segmenter::kMaxCapacity + 4096));
  if (config.ofi.fc) {
    ofi_fc_ = *config.ofi.fc;
    ofi_search_pending_ = false;
  }
  if (info.accel.range > 0.0) saturation_level_ = (1.0 - config.saturation_fraction) * info.accel.range;
  if (info.gyro_range > 0.0) gyro_saturation_ = (1.0 - config.attitude.gyro_saturation_fraction) * info.gyro_range;
  bias_decay_ = config.attitude.bias_tau_s > 0.0 ? std::exp(-1.0 / (fs_ * config.attitude.bias_tau_s)) : 1.0;
  level_n_ = std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(config.attitude.rest_min_s * fs_)));
  stance_certain_n_ =
      std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(config.gait.stance_certain_s * fs_)));
}

double StreamPipeline::rest_limit(const RestStatistics& rest) const {
  // Spread (max − min) allowed in a rest window: rest_sigma "σ" on each side of the mean, never below a
  // few quantisation steps. σ is the datasheet's, or the window's own where that is higher (a sensor
  // noisier than its datasheet), up to kNoiseFactor times the datasheet (beyond, it is motion:
  // feed_calibration refuses before asking).
  // The seed paper's modes (fixed windows, marks) keep its rule, the datasheet's σ: a window is taken only
  // when it is as quiet as the datasheet says (docs/VALIDATION.md was reproduced so).
  const double datasheet = info_.accel.datasheet_sigma() > 0.0 ? info_.accel.datasheet_sigma() : 0.025;
  const SegmentationMode mode = config_.segmentation.mode;
  const bool human = mode == SegmentationMode::kMotion || mode == SegmentationMode::kGait;
  const double sigma =
      human ? std::max(datasheet, std::min(rest.sigma.maxCoeff(), kNoiseFactor * datasheet)) : datasheet;
  return std::max({2.0 * config_.segmentation.rest_sigma * sigma, 4.0 * info_.accel.resolution, 0.02});
}

bool StreamPipeline::closing_soon() const {
  if (gait_) return gait_->may_close_soon();
  if (!segmenter_) return false;
  if (config_.segmentation.mode != SegmentationMode::kMotion) return true;
  return segmenter_->may_close_soon();
}

void StreamPipeline::process(const StreamItem& item, EventSink& sink) {
  if (item.is_command)
    process_command(item.command, sink);
  else
    process_sample(item.sample, sink);
}

void StreamPipeline::process_sample(const RawSample& raw, EventSink& sink) {
  if (!finite(raw.acc)) {
    ++counters_.rejected;
    return;
  }
  ++counters_.samples;
  counters_.lost += raw.lost_before;
  const HostTime host = clock_.update(raw.t, raw.host_ns);

  CalibratedSample s;
  s.t = raw.t;
  s.flags = raw.flags;
  s.lost_before = raw.lost_before;
  s.acc = (raw.flags & kAccInCounts) ? acc_cal_(raw.acc) : raw.acc;
  counts_ = counts_ || (raw.flags & kAccInCounts) != 0;
  if (raw.flags & kMagValid) s.mag = (raw.flags & kMagInCounts) ? mag_cal_(raw.mag) : raw.mag;
  if (raw.flags & kGyroValid) s.gyro = (raw.flags & kGyroInCounts) ? gyro_cal_(raw.gyro) : raw.gyro;
  // A reading that is not finite is no reading (the attitude holds the last rate and says so).
  if (!finite(s.gyro)) s.flags &= ~static_cast<std::uint32_t>(kGyroValid);
  if (!finite(s.mag)) s.flags &= ~static_cast<std::uint32_t>(kMagValid);
  last_t_ = s.t;

  const std::uint64_t index = next_index_++;
  RingSample& r = slot(index);
  r.t = s.t;
  r.f = s.acc;
  r.w = s.gyro;
  r.m = s.mag;
  r.q = attitude_;
  r.lost_before = s.lost_before;
  r.bits = 0;
  if (s.flags & kGyroValid) r.bits |= kRingGyro;
  if (s.flags & kMagValid) r.bits |= kRingMag;
  if (saturation_level_ > 0.0 && (s.acc.cwiseAbs().maxCoeff() >= saturation_level_ || (s.flags & kDeviceClipped) != 0))
    r.bits |= kRingSaturated;
  if ((s.flags & kGyroValid) && ((s.flags & kGyroClipped) != 0 ||
                                  (gyro_saturation_ > 0.0 && s.gyro.cwiseAbs().maxCoeff() >= gyro_saturation_)))
    r.bits |= kRingGyroSaturated;

  const bool in_segment = (segmenter_ && segmenter_->in_segment()) || (gait_ && gait_->in_segment());
  if ((!calibrated_ || recalibrate_) && !in_segment) {
    // The first calibration may run the window's samples through the segmentation (so that the rest it
    // found is the first segment's rest before).
    if (const auto refeed = feed_calibration(s, index, sink))
      for (std::uint64_t i = *refeed; i < index; ++i) advance(i, sink, nullptr);
  }

  SampleEvent sample_event;
  const bool publish_sample = sample_decimation_ > 0 && (sample_index_++ % sample_decimation_) == 0;
  if (publish_sample) {
    sample_event.stream = id_;
    sample_event.sample = s;
    sample_event.host = host;
  }
  if (calibrated_) advance(index, sink, publish_sample ? &sample_event : nullptr);
  if (publish_sample) sink.emit(sample_event);
}

std::optional<std::uint64_t> StreamPipeline::feed_calibration(const CalibratedSample& s, std::uint64_t index,
                                                             EventSink& sink) {
  const bool first = !calibrated_;
  auto refuse = [&](const Error& error) {
    // Not at rest (or unusable): say so once per request.
    ++counters_.calibration_refusals;
    if (counters_.calibration_refusals == 1 || recalibrate_) {
      CalibrationResult refused;
      refused.stream = id_;
      refused.kind = CalibrationKind::kOrientation;
      refused.t = s.t;
      refused.ok = false;
      refused.error = static_cast<std::uint32_t>(error.code);
      sink.emit(refused);
    }
  };
  auto linearise = [&](std::size_t count) {
    const std::size_t size = window_.size();
    for (std::size_t i = 0; i < count; ++i) window_linear_[i] = window_[(window_head_ + size - count + i) % size];
    return std::span<const CalibratedSample>(window_linear_.data(), count);
  };
  auto try_calibrate = [&](std::span<const CalibratedSample> window) -> bool {
    auto stats = rest_statistics(window);
    Expected<OrientationResult> result = stats ? Expected<OrientationResult>(OrientationResult{}) : stats.error();
    if (stats) {
      const double datasheet = info_.accel.datasheet_sigma() > 0.0 ? info_.accel.datasheet_sigma() : 0.025;
      if (stats->sigma.maxCoeff() > kNoiseFactor * datasheet)
        result = make_error(Errc::kNotAtRest, "not at rest: acceleration noise above 10× the datasheet's");
      else if (drifting(window, std::max({datasheet, info_.accel.resolution, 1e-4})))
        result = make_error(Errc::kNotAtRest, "not at rest: the acceleration drifts across the window");
      else if (stats->gyro_samples == stats->samples && stats->gyro_sigma.maxCoeff() > kMaxRestGyroSigma)
        result = make_error(Errc::kNotAtRest, "not at rest: the gyro shows rotation");
      else
        result = calibrate_orientation(window, rest_limit(*stats));
    }
    if (!result) {
      refuse(result.error());
      return false;
    }
    finish_calibration(*result, s.t, sink);
    // The window was a rest the segmentation did not see: a motion right after it starts from rest.
    if (segmenter_) segmenter_->rest_observed(window.size());
    return true;
  };
  auto reset_sums = [&] {
    window_sum_ = window_sq_ = window_gyro_sum_ = window_gyro_sq_ = Vec3::Zero();
    window_gyro_ = 0;
  };
  auto add_sums = [&](const CalibratedSample& x) {
    window_sum_ += x.acc;
    window_sq_ += x.acc.cwiseProduct(x.acc);
    if ((x.flags & kGyroValid) != 0) {
      window_gyro_sum_ += x.gyro;
      window_gyro_sq_ += x.gyro.cwiseProduct(x.gyro);
      ++window_gyro_;
    }
  };

  // Motion before the window is full: the rest so far calibrates if it is long enough (a walk may start
  // with half a second of standing, HUMAN_MOTION §2). Motion = a sample beyond onset_sigma of the rest
  // so far, in its own measured noise (at least the datasheet's and a quantisation step).
  if (window_fill_ >= window_min_) {
    const auto n = static_cast<double>(window_fill_);
    const Vec3 mean = window_sum_ / n;
    const Vec3 var = ((window_sq_ / n - mean.cwiseProduct(mean)) * (n / (n - 1.0))).cwiseMax(0.0);
    const double floor = std::max({info_.accel.datasheet_sigma(), info_.accel.resolution, 1e-4});
    const Vec3 sigma = var.cwiseSqrt().cwiseMax(floor);
    bool onset = ((s.acc - mean).cwiseAbs().array() > config_.segmentation.onset_sigma * sigma.array()).any();
    if (!onset && window_gyro_ == window_fill_ && (s.flags & kGyroValid) != 0) {
      const Vec3 gmean = window_gyro_sum_ / n;
      const Vec3 gvar = ((window_gyro_sq_ / n - gmean.cwiseProduct(gmean)) * (n / (n - 1.0))).cwiseMax(0.0);
      const Vec3 gsigma = gvar.cwiseSqrt().cwiseMax(std::max(kMinGyroSigma, 0.5 * config_.still.gyro_noise_floor));
      onset = ((s.gyro - gmean).cwiseAbs().array() > config_.segmentation.onset_sigma * gsigma.array()).any();
    }
    if (onset && window_fill_ < window_.size()) {
      const std::size_t count = window_fill_;
      window_fill_ = 0;
      reset_sums();
      if (try_calibrate(linearise(count)) && first) return index - count;
      return std::nullopt;
    }
  }

  window_[window_head_] = s;
  window_head_ = (window_head_ + 1) % window_.size();
  if (window_fill_ < window_.size()) ++window_fill_;
  add_sums(s);
  if (window_fill_ < window_.size()) return std::nullopt;

  if (try_calibrate(linearise(window_.size()))) {
    window_fill_ = 0;
    reset_sums();
    // Gait mode needs the stance the calibration found (the first stride starts at its middle).
    if (first && gait_) return index + 1 - window_.size();
    return std::nullopt;
  }
  // Try again half a window later.
  window_fill_ = window_.size() / 2;
  reset_sums();
  for (std::size_t i = 0; i < window_fill_; ++i)
    add_sums(window_[(window_head_ + window_.size() - window_fill_ + i) % window_.size()]);
  return std::nullopt;
}

void StreamPipeline::finish_calibration(const OrientationResult& orientation, double t, EventSink& sink) {
  forget_ahead();
  const bool first = !calibrated_;
  orientation_ = orientation;
  const double floor = std::max(info_.accel.resolution / std::sqrt(12.0), 1e-4);
  sigma_ = orientation_.rest.sigma.cwiseMax(Vec3::Constant(floor));
  phi_ = orientation_.rest.phi;
  const RestStatistics& rest = orientation_.rest;
  if (first) {
    // The attitude is followed through segments that start and end at rest (motion, gait): their rests
    // level it. Fixed and marks windows need not start at rest; they keep the orientation found at rest.
    const SegmentationMode mode = config_.segmentation.mode;
    gyro_path_ = config_.attitude.source != AttitudeSource::kAccelerometer && info_.has_gyro &&
                 rest.gyro_samples == rest.samples &&
                 (mode == SegmentationMode::kMotion || mode == SegmentationMode::kGait);
  }
  if (gyro_path_) {
    attitude_ = Quat(orientation_.rotation).normalized();
    levelled_ = attitude_;
    bias_ = rest.mean_gyro;
    bias_sum_ = rest.mean_gyro * static_cast<double>(rest.gyro_samples);
    bias_weight_ = static_cast<double>(rest.gyro_samples);
    gyro_sigma_ = rest.gyro_sigma.cwiseMax(Vec3::Constant(kMinGyroSigma));
    have_rate_ = false;
    magnetic_ = orientation_.used_magnetometer ? magnetic_reference(rest.mean_mag, rest.mean_acc) : MagneticReference{};
  }
  const double seg_sigma = sigma_.maxCoeff();
  if (config_.segmentation.mode == SegmentationMode::kGait) {
    if (!gait_) {
      gait_.emplace(config_.gait, fs_);
      still_.emplace(std::max<std::size_t>(3, static_cast<std::size_t>(std::lround(config_.still.window_s * fs_))));
      noise_cache_.reserve(gait_->capacity() + gait_->max_context());
    }
    // The SHOE statistic in the measured noise, never below the floors (HUMAN_MOTION §1).
    const double sa = std::sqrt(sigma_.squaredNorm() / 3.0);
    const double sg = std::sqrt(gyro_sigma_.squaredNorm() / 3.0);
    still_->set_noise(std::max(sa, config_.still.acc_noise_floor), std::max(sg, config_.still.gyro_noise_floor));
    still_->set_gravity(orientation_.gravity);
    still_->set_bias(bias_);
  } else if (segmenter_) {
    segmenter_->set_sigma(seg_sigma);
  } else {
    segmenter_.emplace(config_.segmentation, config_.ddi_window_s, fs_, seg_sigma);
    // The longest weight vector a segment can need, allocated here rather than on a close.
    noise_cache_.reserve(segmenter_->capacity() + segmenter_->max_context());
  }
  if (first) {
    const std::size_t longest = ring_.size();
    noise_scratch_.assign(longest, 0.0);
    if (gyro_path_ || gait_) allocate_recompute();
    if (gait_) profile_.assign(longest, Vec3::Zero());
  }
  calibrated_ = true;
  recalibrate_ = false;
  window_fill_ = 0;
  ++counters_.calibrations;

  CalibrationResult done;
  done.stream = id_;
  done.kind = CalibrationKind::kOrientation;
  done.t = t;
  done.ok = true;
  done.used_magnetometer = orientation_.used_magnetometer;
  done.rotation = orientation_.rotation;
  done.gravity = orientation_.gravity;
  done.sigma = sigma_;
  done.phi = phi_;
  sink.emit(done);
}

void StreamPipeline::allocate_recompute() {
  const std::size_t longest = ring_.size();
  seg_t_.assign(longest, 0.0);
  seg_f_.assign(longest, Vec3::Zero());
  seg_w_.assign(longest, Vec3::Zero());
  seg_m_.assign(longest, Vec3::Zero());
  seg_acc_.assign(longest, Vec3::Zero());
  seg_bits_.assign(longest, 0);
  seg_clip_.assign(longest, 0);
  seg_q_.assign(longest, Quat::Identity());
}

void StreamPipeline::advance(std::uint64_t index, EventSink& sink, SampleEvent* sample_event) {
  RingSample& r = slot(index);
  Vec3 acc;
  double gyro_dev = -1.0;
  if (gyro_path_) {
    if ((r.bits & kRingGyro) == 0) attitude_suspect_ = true;
    if ((r.bits & kRingGyro) != 0) {
      gyro_dev = (r.w - bias_).cwiseAbs().cwiseQuotient(gyro_sigma_).maxCoeff();
      // Zero-rate update: a step whose rates at both ends are within the gyro's noise (still_sigma·σω on
      // every axis) is no rotation. A sensor that does not turn then keeps its attitude instead of a
      // random walk of the gyro's noise — which, for an MTi-28's gyro against its ADXL206, puts more
      // into the horizontal motion acceleration than the accelerometer's own noise over a 4 s stroke.
      // Real time only (detection, SAMPLE): a closing segment is recomputed with every rate.
      const double dt = r.t - last_rate_t_;
      const bool turning = std::max(gyro_dev, last_gyro_dev_) >= config_.segmentation.still_sigma;
      if (have_rate_ && turning && std::isfinite(dt) && dt > 0.0 && dt < kMaxGyroStep)
        attitude_ = propagate(attitude_, last_rate_, r.w, bias_, dt);
      last_rate_ = r.w;
      last_rate_t_ = r.t;
      last_gyro_dev_ = gyro_dev;
      have_rate_ = true;
    }
    r.q = attitude_;
    acc = attitude_ * (r.f - acc_bias_) - Vec3(0.0, 0.0, orientation_.gravity);
    bias_sum_ *= bias_decay_;
    bias_weight_ *= bias_decay_;
  } else {
    acc = orientation_.rotation * r.f - Vec3(0.0, 0.0, orientation_.gravity);
  }
  if (sample_event != nullptr) {
    sample_event->motion = acc;
    sample_event->calibrated = true;
  }
  if (gait_)
    advance_gait(index, acc, sink);
  else if (segmenter_)
    advance_motion(index, acc, gyro_dev, sink);
}

void StreamPipeline::advance_motion(std::uint64_t index, const Vec3& acc, double gyro_dev, EventSink& sink) {
  const RingSample& r = slot(index);
  MotionSample m;
  m.t = r.t;
  m.acc = acc;
  m.lost_before = r.lost_before;
  m.saturated = (r.bits & kRingSaturated) != 0;
  m.index = index;
  m.gyro_dev = gyro_dev;
  switch (segmenter_->push(m)) {
    case SegmentEvent::kOpened:
      ++segment_number_;
      sink.emit(SegmentEventInfo{id_, segment_number_, SegmentState::kOpened, segmenter_->opened_at(),
                                 clock_.map(segmenter_->opened_at())});
      break;
    case SegmentEvent::kClosed:
      handle_closed(segmenter_->closed(), sink);
      break;
    case SegmentEvent::kDiscarded:
      ++counters_.discarded;
      sink.emit(SegmentEventInfo{id_, segment_number_, SegmentState::kDiscarded, r.t, clock_.map(r.t)});
      break;
    case SegmentEvent::kNone:
      if (prepared_segment_ != segment_number_) {
        if (const auto shape = segmenter_->ending()) {
          prepare_segment(*shape);
          prepared_segment_ = segment_number_;
        } else if (prepared_long_ != segment_number_) {
          if (const auto longest = segmenter_->too_long_ahead()) {
            prepare_segment(*longest);
            prepared_long_ = segment_number_;
          }
        }
      }
      break;
  }
  if (!gyro_path_ || config_.segmentation.mode != SegmentationMode::kMotion) return;
  // At rest (HUMAN_MOTION §2): level and gyro bias from the rest, the heading carried.
  gyro_still_run_ = gyro_dev >= 0.0 && gyro_dev < config_.segmentation.still_sigma ? gyro_still_run_ + 1 : 0;
  if (!segmenter_->in_segment() && segmenter_->still_run() >= level_n_) {
    rest_update(index, level_n_);
    if ((slot(index).bits & kRingGyro) != 0) add_to_bias(slot(index).w);
    attitude_suspect_ = false;
    return;
  }
  // After a gyro dropout the real-time attitude is not known, and after a turn the bias levelled into it
  // points elsewhere: its motion acceleration may never look still again. Then a run that does not turn,
  // with a constant specific force, levels it even inside a segment. (Not otherwise: mid-stroke the
  // acceleration can vary too slowly for the spread test.) The real-time attitude only serves
  // detection: the estimates recompute every segment at its close.
  if (gyro_still_run_ >= level_n_ &&
      (attitude_suspect_ || rotation_log(levelled_.conjugate() * attitude_).norm() > kRelevelTurn)) {
    Vec3 lo = slot(index).f, hi = lo;
    for (std::size_t k = 1; k < level_n_; ++k) {
      lo = lo.cwiseMin(slot(index - k).f);
      hi = hi.cwiseMax(slot(index - k).f);
    }
    if ((hi - lo).maxCoeff() <= 2.0 * config_.segmentation.rest_sigma * sigma_.maxCoeff()) {
      rest_update(index, level_n_);
      attitude_suspect_ = false;
      // What the velocity test integrated meanwhile was seen through the wrong attitude.
      segmenter_->forget_velocity();
    }
  }
}

void StreamPipeline::rest_update(std::uint64_t index, std::size_t window) {
  // Called while the whole window, the newest sample included, is still: the sensor did not turn in
  // it, so its mean specific force is the current one and levels the current attitude (heading kept).
  Vec3 f = Vec3::Zero(), m = Vec3::Zero();
  bool all_mag = true;
  for (std::size_t k = 0; k < window; ++k) {
    const RingSample& r = slot(index - k);
    f += r.f - acc_bias_;
    m += r.m;
    all_mag = all_mag && (r.bits & kRingMag) != 0;
  }
  if (!f.allFinite() || !(f.norm() > 0.0)) return;
  attitude_ = level(f, attitude_);
  levelled_ = attitude_;
  // The carried heading follows a trusted magnetometer slowly (HUMAN_MOTION §2): over a segment the
  // gyro's heading is the better one, over minutes the magnetometer's.
  if (all_mag && magnetic_.valid && config_.attitude.mag_heading_tau_s > 0.0 &&
      magnetometer_trusted(magnetic_, magnetic_reference(m, f), config_.attitude.mag_norm_tolerance,
                           config_.attitude.mag_dip_tolerance_deg * kDegree)) {
    if (auto r = triad(f, m)) {
      const double error = heading_change(attitude_, Quat(*r));
      const double gain = std::min(1.0, 1.0 / (fs_ * config_.attitude.mag_heading_tau_s));
      attitude_ = (Quat(Eigen::AngleAxisd(gain * error, Vec3::UnitZ())) * attitude_).normalized();
    }
  }
}

void StreamPipeline::add_to_bias(const Vec3& w) {
  forget_ahead();  // a stride computed ahead used the bias before this sample
  bias_sum_ += w;
  bias_weight_ += 1.0;
  bias_ = bias_sum_ / bias_weight_;
}

void StreamPipeline::advance_gait(std::uint64_t index, const Vec3& acc, EventSink& sink) {
  const RingSample& r = slot(index);
  if (r.lost_before > 0) {
    // The samples either side of a gap are not one window.
    still_->reset();
    gait_->break_stance();
  }
  // The velocity since the last stance (real-time attitude): a stance is where it can be zero.
  if (gyro_path_) velocity_ += acc / fs_;
  const auto statistic = still_->push(r.f, r.w, (r.bits & kRingGyro) != 0);
  if (!statistic) return;
  const std::uint64_t c = index - still_->delay();  // the window's centre, whose statistic this is
  const RingSample& rc = slot(c);
  // Still for the SHOE test, and — with a gyro, whose attitude makes the velocity since the last stance
  // worth reading — not moving at more than max_stance_speed: mid-swing a foot can, for a few
  // milliseconds, neither turn nor accelerate while it moves at twice the walking speed. A run still
  // for stance_certain_s is a stance whatever the velocity says (a clipped heel strike leaves it off).
  bool still = *statistic < config_.still.gamma;
  shoe_run_ = still ? shoe_run_ + 1 : 0;
  if (still && gyro_path_) {
    if (velocity_.norm() > config_.gait.max_stance_speed && shoe_run_ < stance_certain_n_)
      still = false;
    else
      velocity_ = Vec3::Zero();
  }
  auto deep_still = [&](const RingSample& x) {
    return (x.bits & kRingGyro) != 0 &&
           (x.w - bias_).cwiseAbs().cwiseQuotient(gyro_sigma_).maxCoeff() < config_.segmentation.still_sigma;
  };
  // A stance's core (GaitSample::core): every gyro axis within max(still_sigma·σg, core_rate).
  const bool core = still && (rc.bits & kRingGyro) != 0 &&
                    ((rc.w - bias_).cwiseAbs().array() <=
                     (config_.segmentation.still_sigma * gyro_sigma_).cwiseMax(config_.gait.core_rate).array())
                        .all();
  // A still sample's rate measures the gyro bias (taken in below, after the stride this sample may
  // close: its results, computed ahead, used the bias before this sample).
  const bool bias_sample = still && gyro_path_ && deep_still(rc);
  // Levelling needs the newest sample of the window still too (the window runs W/2 ahead of c).
  if (bias_sample && deep_still(r) && index >= still_->window()) rest_update(index, still_->window());
  GaitSample g;
  g.index = c;
  g.t = rc.t;
  g.still = still;
  g.core = core;
  g.lost_before = rc.lost_before;
  g.saturated = (rc.bits & kRingSaturated) != 0;
  const SegmentEvent event = gait_->push(g);
  switch (event) {
    case SegmentEvent::kOpened:
      ++segment_number_;
      sink.emit(SegmentEventInfo{id_, segment_number_, SegmentState::kOpened, slot(gait_->first_index()).t,
                                 clock_.map(slot(gait_->first_index()).t)});
      break;
    case SegmentEvent::kClosed:
      handle_closed(gait_->closed(), sink);
      if (gait_->opened_pending()) {
        ++segment_number_;
        sink.emit(SegmentEventInfo{id_, segment_number_, SegmentState::kOpened, slot(gait_->first_index()).t,
                                 clock_.map(slot(gait_->first_index()).t)});
      }
      break;
    case SegmentEvent::kDiscarded:
      ++counters_.discarded;
      sink.emit(SegmentEventInfo{id_, segment_number_, SegmentState::kDiscarded, rc.t, clock_.map(rc.t)});
      break;
    case SegmentEvent::kNone:
      break;
  }
  if (bias_sample) {
    add_to_bias(rc.w);
    still_->set_bias(bias_);
  }
  if (event == SegmentEvent::kNone)
    if (const auto shape = gait_->ending()) prepare_stride(*shape);
  if (gait_->bout_ended()) end_bout(sink);
}

void StreamPipeline::process_command(const StreamCommand& command, EventSink& sink) {
  forget_ahead();  // a calibration, a lost device or a seed changes what a stride's close computes
  switch (command.kind) {
    case StreamCommand::Kind::kMark:
      if (segmenter_) segmenter_->mark(last_t_);
      sink.emit(MarkEvent{id_, command.id, last_t_, clock_.map(last_t_)});
      break;
    case StreamCommand::Kind::kCalibrateOfi:
      if (!config_.ofi.fc) ofi_search_pending_ = true;
      [[fallthrough]];
    case StreamCommand::Kind::kCalibrate:
      recalibrate_ = true;
      window_fill_ = 0;
      break;
    case StreamCommand::Kind::kDeviceLost:
      if (segmenter_ && segmenter_->flush_lost() == SegmentEvent::kClosed) handle_closed(segmenter_->closed(), sink);
      if (gait_) {
        if (gait_->flush_lost() == SegmentEvent::kClosed) handle_closed(gait_->closed(), sink);
        end_bout(sink);
        still_->reset();
      }
      have_rate_ = false;
      window_fill_ = 0;
      clock_.reset();  // a reconnect restarts the device clock
      break;
    case StreamCommand::Kind::kEndOfInput:
      // A recording that stops while the subject still walks has a bout all the same: its strides
      // were published, so its BOUT is too.
      if (gait_) end_bout(sink);
      break;
    case StreamCommand::Kind::kSnapshot:
      sink.emit(StreamStateEvent{id_, snapshot()});
      break;
    case StreamCommand::Kind::kSeed:  // the engine applies it with its seed (StreamInput::push_seed)
      break;
  }
}

StreamSeed StreamPipeline::snapshot() const {
  StreamSeed s;
  s.t = last_t_;
  s.samples = counters_.samples;
  s.calibrated = calibrated_;
  if (!calibrated_) return s;
  s.orientation = orientation_;
  s.gyro_path = gyro_path_;
  s.attitude = attitude_;
  s.levelled = levelled_;
  s.bias = bias_;
  s.bias_sum = bias_sum_;
  s.bias_weight = bias_weight_;
  s.gyro_sigma = gyro_sigma_;
  s.acc_bias = acc_bias_;
  s.have_rate = have_rate_;
  s.last_rate = last_rate_;
  s.last_rate_t = last_rate_t_;
  s.last_gyro_dev = last_gyro_dev_;
  s.in_segment = (segmenter_ && segmenter_->in_segment()) || (gait_ && gait_->in_segment());
  s.segment_number = segment_number_;
  if (segmenter_) s.segmenter = segmenter_->snapshot();
  s.has_ofi_fc = ofi_fc_.has_value();
  s.ofi_fc = ofi_fc_.value_or(0.0);
  s.ofi_search_pending = ofi_search_pending_;
  return s;
}

void StreamPipeline::seed(const StreamSeed& seed, EventSink& sink) {
  forget_ahead();
  if (!seed.calibrated) return;
  // What the samples before the seed built is not the live state: start segmentation afresh.
  segmenter_.reset();
  if (gait_) {
    gait_.reset();
    still_.reset();
  }
  const bool first = !calibrated_;
  calibrated_ = false;  // finish_calibration() takes the seed's rest as the first one (gyro path decision)
  // The samples before the seed were on another timeline (SessionHost::resume_at shifts what follows).
  clock_.reset();
  last_t_ = seed.t;
  finish_calibration(seed.orientation, seed.t, sink);
  if (!first) counters_.calibrations -= 1;  // a resumption, not one more calibration
  gyro_path_ = seed.gyro_path && info_.has_gyro;  // decided live at the first calibration
  if (gyro_path_ && seg_t_.size() != ring_.size()) allocate_recompute();
  attitude_ = seed.attitude;  // as it was, to the bit (the decoder checked it is a rotation)
  levelled_ = seed.levelled;
  bias_ = seed.bias;
  bias_sum_ = seed.bias_sum;
  bias_weight_ = seed.bias_weight;
  gyro_sigma_ = seed.gyro_sigma;
  acc_bias_ = seed.acc_bias;
  have_rate_ = seed.have_rate;
  last_rate_ = seed.last_rate;
  last_rate_t_ = seed.last_rate_t;
  last_gyro_dev_ = seed.last_gyro_dev;
  gyro_still_run_ = 0;
  attitude_suspect_ = false;
  // The segment open at the snapshot keeps the number it had live (no new SEGMENT opened for it).
  segment_number_ = seed.segment_number;
  const bool open = segmenter_ && seed.in_segment && segment_number_ > 0;
  prepared_segment_ = prepared_long_ = open ? segment_number_ - 1 : segment_number_;
  if (segmenter_) {
    SegmenterSeed segmenter = seed.segmenter;
    segmenter.in_segment = open;
    segmenter_->seed(segmenter);
  }
  if (!config_.ofi.fc) {
    if (seed.has_ofi_fc && std::isfinite(seed.ofi_fc)) ofi_fc_ = seed.ofi_fc;
    ofi_search_pending_ = seed.ofi_search_pending;
  }
}

bool StreamPipeline::recompute(const ClosedSegment& segment, SegmentResult& result, SegmentInput& input,
                               CloseEffects& effects) {
  const std::uint64_t first = segment.first_index;
  const std::size_t n_samples = segment.samples;
  const auto held = ring_context(segment);
  if (n_samples < 2 || !held) return false;
  const std::size_t before = held->before, after = held->after;
  const std::size_t total = before + n_samples + after;
  if (total > seg_t_.size()) return false;
  for (std::size_t k = 0; k < total; ++k) {
    const RingSample& r = slot(first - before + k);
    seg_t_[k] = r.t;
    seg_f_[k] = r.f;
    seg_w_[k] = r.w;
    seg_m_[k] = r.m;
    seg_bits_[k] = r.bits & (kRingGyro | kRingMag);
    if ((r.bits & kRingGyroSaturated) != 0) result.quality |= kQualityGyroSaturated;
  }
  if (gait_) {
    // Gait strides are cut on indices: the flags the samples carry, exactly over the stride. Clipping
    // as short as a heel strike's impact is expected of a foot IMU (HUMAN_MOTION §4); the stance after
    // it resets the velocity the clipped part of the pulse leaves, so it only informs.
    std::size_t run = 0, longest = 0;
    for (std::size_t k = 0; k < n_samples; ++k) {
      const RingSample& r = slot(first + k);
      if (k > 0 && r.lost_before > 0) {
        result.quality |= kQualityGap;
        result.lost_samples += r.lost_before;
      }
      seg_clip_[k] = (r.bits & kRingSaturated) != 0 ? 1 : 0;
      run = seg_clip_[k] != 0 ? run + 1 : 0;
      longest = std::max(longest, run);
    }
    if (longest > 0)
      result.quality |= static_cast<double>(longest) / fs_ <= config_.gait.max_clip_s ? kQualityImpactClipped
                                                                                       : kQualitySaturated;
    result.t_start = slot(first).t;
    result.t_end = slot(first + n_samples - 1).t;
  }
  input.acc = std::span<const Vec3>(seg_acc_.data(), n_samples);
  input.rest_window = std::clamp<std::size_t>(segment.rest_window, 1, n_samples);
  input.context = RestContext{};
  input.context.before = before;
  input.context.after = after;

  if (!gyro_path_) {
    // Gait mode without a gyro: the rest's orientation, and the flag that says it cannot be followed.
    const Vec3 gravity(0.0, 0.0, orientation_.gravity);
    for (std::size_t k = 0; k < total; ++k) {
      const Vec3 a = orientation_.rotation * seg_f_[k] - gravity;
      if (k < before)
        input.context.before_mean += a;
      else if (k < before + n_samples)
        seg_acc_[k - before] = a;
      else
        input.context.after_mean += a;
    }
    if (before > 0) input.context.before_mean /= static_cast<double>(before);
    if (after > 0) input.context.after_mean /= static_cast<double>(after);
    input.rotation = orientation_.rotation;
    result.quality |= kQualityNoGyro;
    return true;
  }

  SegmentSamples samples;
  samples.t = std::span<const double>(seg_t_.data(), total);
  samples.f = std::span<const Vec3>(seg_f_.data(), total);
  samples.w = std::span<const Vec3>(seg_w_.data(), total);
  samples.m = std::span<const Vec3>(seg_m_.data(), total);
  samples.bits = std::span<const std::uint8_t>(seg_bits_.data(), total);
  samples.before = before;
  samples.samples = n_samples;
  samples.after = after;
  samples.rest_window = input.rest_window;
  SegmentAttitudeInputs inputs;
  inputs.reference = slot(first).q;
  inputs.bias = bias_;
  inputs.acc_bias = acc_bias_;
  // The bias is measured only between two rests that were rests: a segment that ran out of time, lost
  // its device or does not start and end still has no end rest to compare.
  const bool rests = (segment.quality & (kQualityTooLong | kQualityDeviceLost | kQualityNotAtRest)) == 0;
  inputs.bias_min_rotation = rests ? config_.attitude.acc_bias_min_rotation_deg * kDegree : 0.0;
  inputs.bias_max = config_.attitude.acc_bias_max;
  inputs.magnetic = magnetic_;
  inputs.mag_norm_tolerance = config_.attitude.mag_norm_tolerance;
  inputs.mag_dip_tolerance = config_.attitude.mag_dip_tolerance_deg * kDegree;
  auto attitude = reconstruct_segment(samples, inputs, seg_acc_, seg_q_);
  if (!attitude) return false;
  if (attitude->gyro_missing) result.quality |= kQualityNoGyro;
  if (attitude->mag_disturbed) result.quality |= kQualityMagDisturbed;
  const double correction = attitude->correction.norm();
  if (correction > config_.attitude.drift_limit_deg * kDegree) result.quality |= kQualityAttitudeDrift;
  result.attitude_tracked = true;
  result.turn = attitude->turn;
  result.attitude_correction = correction;
  input.context.before_mean = attitude->before_mean;
  input.context.after_mean = attitude->after_mean;
  input.rotation = attitude->start.toRotationMatrix();
  gravity_ = attitude->gravity;
  if (attitude->acc_bias_estimated) effects.acc_bias = attitude->acc_bias;
  // The real-time attitude takes the same correction when the segment is published, so the next
  // segment starts from it.
  const std::size_t last = n_samples + after - 1;
  effects.correction = attitude->last * slot(first + last).q.conjugate();
  return true;
}

void StreamPipeline::apply(const CloseEffects& effects) {
  if (effects.acc_bias) acc_bias_ = *effects.acc_bias;
  if (effects.correction) {
    attitude_ = (*effects.correction * attitude_).normalized();
    levelled_ = attitude_;  // the segment's end rest levelled it
  }
}

// Every result of a closed segment, without publishing it or changing what the next samples see (the
// real-time attitude's correction and the accelerometer bias go to `effects`). False when there is
// nothing to publish. `sink` receives the OFI cut-off search's result; without one (a stride computed
// ahead) a segment that would run the search is not computed (false).
bool StreamPipeline::compute_segment(const ClosedSegment& segment, SegmentResult& result, SegmentInput& input,
                                     CloseEffects& effects, EventSink* sink) {
  result.stream = id_;
  result.segment = segment_number_;
  result.t_start = segment.t_start;
  result.t_end = segment.t_end;
  result.samples = static_cast<std::uint32_t>(segment.samples);
  result.duration = segment.samples == 0 ? 0.0 : static_cast<double>(segment.samples - 1) / fs_;
  result.axis = config_.axis;
  result.primary = config_.primary;
  result.quality = segment.quality;
  result.lost_samples = segment.lost_samples;
  // Counts converted with default (not device-read) parameters: the intrinsic calibration is nominal.
  if (counts_ && !info_.accel_cal.from_device) result.quality |= kQualityUncalibrated;

  gravity_ = orientation_.gravity;
  if (gyro_path_ || gait_) {
    const bool recomputed = recompute(segment, result, input, effects);
    if (recomputed && gait_ && (result.quality & kQualityImpactClipped) != 0) {
      // The clipped heel strike's lost velocity, put back where it was lost (docs/METHODS.md
      // "Clipped impacts"): every method then integrates the repaired samples.
      (void)restore_clipped_velocity(std::span<Vec3>(seg_acc_.data(), input.acc.size()),
                                     std::span<const std::uint8_t>(seg_clip_.data(), input.acc.size()), fs_,
                                     input.rest_window, input.context);
    }
    if (!recomputed) {
      // The samples are not all in the ring (cannot happen with its size) or not usable: publish what
      // the real-time path saw, flagged, rather than nothing.
      if (segment.acc.size() < 2) return false;
      input.acc = segment.acc;
      input.rest_window = segment.rest_window;
      input.context = segment.context;
      input.rotation = Quat(slot(segment.first_index).q).toRotationMatrix();
      result.quality |= kQualityNoGyro;
    }
  } else {
    input.acc = segment.acc;
    input.rest_window = segment.rest_window;
    input.context = segment.context;
    input.rotation = orientation_.rotation;
    // HUMAN_MOTION §3: without a gyro the attitude is held, which is right only if the sensor came back
    // to the tilt it left: compare the two rests' gravity directions.
    const std::uint64_t oldest = next_index_ > ring_.size() ? next_index_ - ring_.size() : 0;
    const std::size_t n = std::clamp<std::size_t>(segment.rest_window, 1, std::max<std::size_t>(1, segment.samples));
    if (segment.samples >= 2 && segment.first_index >= oldest) {
      Vec3 fs = Vec3::Zero(), fe = Vec3::Zero();
      for (std::size_t k = 0; k < n; ++k) {
        fs += slot(segment.first_index + k).f;
        fe += slot(segment.first_index + segment.samples - n + k).f;
      }
      const double cosine = fs.normalized().dot(fe.normalized());
      if (std::isfinite(cosine) && std::acos(std::clamp(cosine, -1.0, 1.0)) > config_.attitude.tilt_limit_deg * kDegree)
        result.quality |= kQualityRotated;
    }
  }

  const bool trustworthy = (result.quality & kInvalidatingFlags) == 0;
  if (ofi_search_pending_ && trustworthy && config_.methods.contains(Method::kOfi) && input.acc.size() >= 3) {
    if (sink == nullptr) return false;  // ahead: the search is left to the closing sample
    // The search runs on one global axis: the configured one, or for `travel` the horizontal axis the
    // segment moved along most.
    Axis search_axis = config_.axis;
    if (search_axis == Axis::kTravel) {
      Vec3 peak = Vec3::Zero();
      for (const Vec3& a : input.acc) peak = peak.cwiseMax(a.cwiseAbs());
      search_axis = peak.x() >= peak.y() ? Axis::kX : Axis::kY;
    }
    const int ax = static_cast<int>(search_axis);
    const Vec3 w = input.rotation.row(ax).transpose();
    // σ and φ of the axis component: variance-weighted mix of the sensor axes.
    const double var = (w.array().square() * sigma_.array().square()).sum();
    const double phi = var > 0.0 ? (w.array().square() * sigma_.array().square() * phi_.array()).sum() / var : 0.0;
    auto search = ofi_search(input.acc, fs_, search_axis, input.rest_window, config_.ofi, std::sqrt(var), phi,
                             workspace_, input.context);
    if (search) {
      ofi_fc_ = search->fc;
      ofi_closed_ = search->closed;
      ofi_search_pending_ = false;
      CalibrationResult cal;
      cal.stream = id_;
      cal.kind = CalibrationKind::kOfi;
      cal.t = result.t_end;
      cal.ok = true;
      cal.ofi_fc = search->fc;
      cal.ofi_closed = search->closed;
      sink->emit(cal);
    }
  }

  estimate_segment(input, result);
  if (gait_) fill_stride(input, result);
  return true;
}

void StreamPipeline::handle_closed(const ClosedSegment& segment, EventSink& sink) {
  SegmentResult result;
  SegmentInput input;
  CloseEffects effects;
  const bool ahead = ahead_matches(segment);
  if (ahead) {
    // Computed on an earlier sample from the same samples and state (prepare_stride()).
    result = ahead_.result;
    input = ahead_.input;
    effects = ahead_.effects;
    last_params_ = ahead_.params;
    ++counters_.computed_ahead;
  }
  forget_ahead();  // used, or of another shape
  if (!ahead && !compute_segment(segment, result, input, effects, &sink)) {
    ++counters_.discarded;
    sink.emit(SegmentEventInfo{id_, segment_number_, SegmentState::kDiscarded, segment.t_end,
                               clock_.map(segment.t_end)});
    return;
  }
  apply(effects);
  if (gait_) {
    // A weight shift or a shuffle while standing is not a stride.
    if (result.stride.present && result.stride.length < config_.gait.min_stride_m &&
        (result.quality & kQualityDeviceLost) == 0) {
      ++counters_.discarded;
      sink.emit(SegmentEventInfo{id_, segment_number_, SegmentState::kDiscarded, result.t_end,
                                 clock_.map(result.t_end)});
      return;
    }
    if (result.stride.present) {
      if (!bout_open_) {
        bout_ = Bout{};
        bout_.number = static_cast<std::uint32_t>(counters_.bouts + 1);
        bout_.t_start = result.t_start;
        bout_open_ = true;
      }
      result.stride.bout = bout_.number;
      result.stride.number = ++bout_.strides;
      bout_.t_end = result.t_end;
      if (result.valid) {
        ++bout_.valid;
        bout_.distance += result.stride.length;
        bout_.time += result.stride.time;
      }
    }
  }
  result.host_start = clock_.map(result.t_start);
  result.host_end = clock_.map(result.t_end);
  ++counters_.segments;
  if (observer_) observer_(result, input.acc, last_params_);
  sink.emit(result);
  sink.emit(SegmentEventInfo{id_, segment_number_, SegmentState::kClosed, result.t_end, result.host_end});
}

namespace {

bool same_shape(const ClosedSegment& a, const ClosedSegment& b) {
  return a.samples == b.samples && a.first_index == b.first_index && a.t_start == b.t_start && a.t_end == b.t_end &&
         a.quality == b.quality && a.lost_samples == b.lost_samples && a.rest_window == b.rest_window &&
         a.context.before == b.context.before && a.context.after == b.context.after && a.acc.empty() && b.acc.empty();
}

}  // namespace

// Gait mode: once a stance has had its first non-still sample, the stride it closes is known
// (GaitSegmenter::ending()) and every sample of it and of its rest after is in the ring — the close
// comes min_swing_s later, when the stance has surely ended. Its results are computed now, with
// compute_segment() on the same state, and only published by the closing sample (whose DISTANCE a
// client waits for: a gyro-path stride costs ~60 µs to compute). Computed once per shape; forgotten
// when a state the computation reads changes (the gyro bias at a still sample, a command, a
// calibration) or the stance resumes with another shape.
void StreamPipeline::prepare_stride(const ClosedSegment& shape) {
  if (!compute_ahead_) return;
  if (ahead_.tried && ahead_.segment == segment_number_ && same_shape(ahead_.shape, shape)) return;
  ahead_.tried = true;
  ahead_.ready = false;
  ahead_.segment = segment_number_;
  ahead_.shape = shape;
  ahead_.result = SegmentResult{};
  ahead_.input = SegmentInput{};
  ahead_.effects = CloseEffects{};
  if (!compute_segment(shape, ahead_.result, ahead_.input, ahead_.effects, nullptr)) return;
  ahead_.params = last_params_;
  ahead_.ready = true;
}

bool StreamPipeline::ahead_matches(const ClosedSegment& segment) const {
  if (!ahead_.tried || !ahead_.ready || ahead_.segment != segment_number_ || !same_shape(ahead_.shape, segment))
    return false;
  // recompute() takes the rest context the ring still holds: the same now as then.
  const auto held = ring_context(segment);
  return held && held->before == ahead_.input.context.before && held->after == ahead_.input.context.after;
}

std::optional<StreamPipeline::RingContext> StreamPipeline::ring_context(const ClosedSegment& segment) const {
  const std::uint64_t oldest = next_index_ > ring_.size() ? next_index_ - ring_.size() : 0;
  const std::uint64_t first = segment.first_index;
  if (first < oldest || first + segment.samples > next_index_) return std::nullopt;
  return RingContext{
      std::min<std::size_t>(segment.context.before, static_cast<std::size_t>(first - oldest)),
      std::min<std::size_t>(segment.context.after, static_cast<std::size_t>(next_index_ - first - segment.samples))};
}

EstimatorParams StreamPipeline::segment_params(std::size_t rest_window, const RestContext& context) const {
  EstimatorParams params;
  params.fs = fs_;
  params.rest_window = std::max<std::size_t>(1, rest_window);
  params.rest_context = context;
  params.ofi_close = config_.ofi.close;
  params.ofi_beta = config_.ofi.beta;
  return params;
}

// The motion has ended and the segment's samples are final; only the rest after it is still to
// come. Do now what does not depend on that rest, so that the closing sample, whose DISTANCE
// clients wait for, has less to do: the noise weights of every method (functions of the length),
// OFI's closure weights and blend curve, and — on the accelerometer-only path, whose motion
// acceleration is final too — the whole estimate and noise of the methods that read the samples
// alone. The same functions on the same inputs: the results are those of a close.
// A segment about to reach max_segment_s (too_long) closes without its motion ending: its length
// is known ahead, its samples only at the close, so then only the weights are prepared.
void StreamPipeline::prepare_segment(const SegmentShape& shape) {
  const std::size_t n = shape.samples;
  EstimatorParams params = segment_params(shape.rest_window, shape.context);
  const Vec3 weights = orientation_.rotation.row(static_cast<int>(config_.axis == Axis::kTravel ? Axis::kX : config_.axis))
                           .transpose();
  for (Method method : kAllMethods) {
    EarlyEstimate& early = early_[static_cast<std::size_t>(method)];
    early.ready = false;
    if (!config_.methods.contains(method)) continue;
    if (method != Method::kOfi) {
      auto c = noise_cache_.weights(method, n, params, false);
      // The gyro path recomputes the acceleration at the close (with the end rest's correction).
      if (gyro_path_ || config_.axis == Axis::kTravel || reads_rest_context(method) || !c || shape.acc.empty())
        continue;
      auto est = estimate(method, shape.acc, params, workspace_);
      if (!est) continue;
      early.estimate = *est;
      early.noise = predicted_noise_rotated(*c, weights, sigma_, phi_);
      early.ready = true;
      continue;
    }
    if (!ofi_fc_) continue;
    params.ofi_fc = *ofi_fc_;
    (void)noise_cache_.ofi_end_velocity(n, params);
    // Which branch OFI takes depends on the rest still to come (its closure test).
    (void)noise_cache_.weights(method, n, params, true);
    (void)noise_cache_.weights(method, n, params, false);
    prepare_estimate(method, n, params, workspace_);
  }
}

void StreamPipeline::estimate_segment(const SegmentInput& input, SegmentResult& result) {
  const std::span<const Vec3> acc = input.acc;
  EstimatorParams params = segment_params(input.rest_window, input.context);
  // The bandwidth test and peak values on the configured axis (travel: the x axis until the estimates
  // say which way the segment went; redone below).
  auto axis_peaks = [&](const Vec3& travel) {
    double peak = 0.0, low = 0.0, slope = 0.0;
    for (std::size_t k = 0; k < acc.size(); ++k) {
      const double a = along_axis(config_.axis, travel, acc[k]);
      peak = std::max(peak, a);
      low = std::min(low, a);
      if (k > 0) slope = std::max(slope, std::abs(a - along_axis(config_.axis, travel, acc[k - 1])) * fs_);
    }
    result.peak_acc = peak;
    result.min_acc = low;
    // A first-order sensor of bandwidth fbw cannot follow slopes beyond ~2π·fbw·|a|: a measured slope
    // near that bound means the true motion was faster than the sensor (Table 5's XS effect).
    const double magnitude = std::max(peak, -low);
    if (info_.accel.bandwidth_hz > 0.0 && magnitude > 0.0 &&
        slope >= 0.5 * 2.0 * std::numbers::pi * info_.accel.bandwidth_hz * magnitude)
      result.quality |= kQualityBandwidth;
  };
  if (config_.axis != Axis::kTravel) axis_peaks(Vec3::UnitX());
  if (!ofi_closed_) result.quality |= kQualityNotClosed;

  // prepare_segment() ran for this segment (it always does unless the segment closed without its
  // motion ending: too long, device lost). The context's means are finite whenever the samples
  // are, as the segmenter accepts finite samples only; checked anyway, as estimate() does.
  const bool early = prepared_segment_ == segment_number_ && input.context.before_mean.allFinite() &&
                     input.context.after_mean.allFinite() && !gyro_path_ && !gait_;
  std::array<std::optional<EstimateResult>, kMethodCount> estimates{};
  for (Method method : kAllMethods) {
    const auto i = static_cast<std::size_t>(method);
    if (!config_.methods.contains(method)) continue;
    if (const EarlyEstimate& e = early_[i]; early && e.ready) {
      estimates[i] = e.estimate;
      continue;
    }
    if (method == Method::kOfi) {
      if (!ofi_fc_) continue;  // no cut-off yet: OFI waits for its calibration segment
      params.ofi_fc = *ofi_fc_;
      // The closure test's noise allowance, 4·σv(T) per global axis (METHODS.md OFI step 3).
      auto cv = noise_cache_.ofi_end_velocity(acc.size(), params);
      if (!cv) continue;
      params.ofi_allowance = ofi_closure_allowance(*cv, input.rotation, sigma_, phi_, config_.ofi.blend_sigmas);
    }
    auto est = estimate(method, acc, params, workspace_);
    if (est) estimates[i] = *est;
  }
  // The direction of travel: the primary's horizontal displacement (the first computed method's if the
  // primary has none).
  const auto primary_index = static_cast<std::size_t>(config_.primary);
  const EstimateResult* lead = estimates[primary_index] ? &*estimates[primary_index] : nullptr;
  for (std::size_t i = 0; lead == nullptr && i < kMethodCount; ++i)
    if (estimates[i]) lead = &*estimates[i];
  result.travel = lead != nullptr ? travel_direction(lead->displacement) : Vec3::UnitX();
  if (config_.axis == Axis::kTravel) axis_peaks(result.travel);

  const double h = 1.0 / fs_;
  const double sigma_gyro = std::sqrt(gyro_sigma_.squaredNorm() / 3.0);
  for (Method method : kAllMethods) {
    const auto i = static_cast<std::size_t>(method);
    MethodEstimate& out = result.estimates[i];
    out.method = method;
    if (!estimates[i]) continue;
    const EstimateResult& est = *estimates[i];
    take_estimate(out, est, config_.axis, result.travel);
    if (const EarlyEstimate& e = early_[i]; early && e.ready) {
      out.noise = e.noise;
      continue;
    }
    if (method == Method::kOfi) {
      out.ofi_fc = params.ofi_fc;
      const int ax = config_.axis == Axis::kTravel
                         ? (std::abs(result.travel.x()) >= std::abs(result.travel.y()) ? 0 : 1)
                         : static_cast<int>(config_.axis);
      out.ofi_blended = est.ofi_blended[static_cast<std::size_t>(ax)];
    }
    EstimatorParams p = params;
    if (method != Method::kOfi) p.ofi_allowance = Vec3::Zero();
    auto c = noise_cache_.weights(method, acc.size(), p, out.ofi_blended);
    if (!c) continue;
    if (!gyro_path_ && config_.axis != Axis::kTravel) {
      out.noise = predicted_noise_rotated(*c, input.rotation.row(static_cast<int>(config_.axis)).transpose(), sigma_,
                                          phi_);
      continue;
    }
    // Each global axis: the acceleration noise through the attitude's use of it, and on the horizontal
    // axes the gyro's tilt random walk (docs/METHODS.md "Noise with the attitude").
    const std::size_t count = c->size();
    if (noise_scratch_.size() < count) continue;
    const std::span<double> adjusted(noise_scratch_.data(), count);
    double tilt = 0.0;
    for (int l = 0; l < 3; ++l) {
      const bool vertical = l == 2;
      double var = 0.0;
      if (gyro_path_) {
        // The level weights and the tilt term depend on the axis only through horizontal or vertical:
        // computed for x, reused for y (a gyro-path close spends most of its time on this noise).
        if (l != 1) {
          attitude_level_weights(*c, input.context.before, acc.size(), input.context.after, input.rest_window,
                                 vertical, adjusted);
          if (!vertical)
            tilt = gyro_tilt_variance(*c, input.context.before, acc.size(), input.context.after, input.rest_window,
                                      gravity_, h, sigma_gyro);
        }
        const double s = predicted_noise_rotated(adjusted, input.rotation.row(l).transpose(), sigma_, phi_);
        var = s * s;
        if (!vertical) var += tilt;
      } else {
        const double s = predicted_noise_rotated(*c, input.rotation.row(l).transpose(), sigma_, phi_);
        var = s * s;
      }
      out.noise_axes[l] = std::sqrt(var);
    }
    if (config_.axis == Axis::kTravel)
      out.noise = std::hypot(result.travel.x() * out.noise_axes.x(), result.travel.y() * out.noise_axes.y());
    else
      out.noise = out.noise_axes[static_cast<int>(config_.axis)];
  }
  last_params_ = params;
  if (ofi_fc_) last_params_.ofi_fc = *ofi_fc_;
  const MethodEstimate& primary = result.estimates[primary_index];
  result.valid = (result.quality & kInvalidatingFlags) == 0 && primary.present && primary.finite;
}

void StreamPipeline::fill_stride(const SegmentInput& input, SegmentResult& result) {
  const MethodEstimate& primary = result.estimates[static_cast<std::size_t>(config_.primary)];
  if (!primary.present || !primary.finite) return;
  StrideResult& stride = result.stride;
  stride.present = true;
  const Vec3& d = primary.vector;
  stride.length = std::hypot(d.x(), d.y());
  stride.time = result.duration;
  stride.turn = result.turn;
  stride.vertical = d.z();
  stride.speed = stride.time > 0.0 ? stride.length / stride.time : 0.0;
  // Clearance: the highest point of the primary's displacement profile above the start.
  EstimatorParams params = last_params_;
  if (config_.primary == Method::kOfi) params.ofi_fc = primary.ofi_fc;
  const std::span<Vec3> profile(profile_.data(), std::min(profile_.size(), input.acc.size()));
  if (profile.size() == input.acc.size() && estimate(config_.primary, input.acc, params, workspace_, profile)) {
    double top = 0.0;
    for (const Vec3& p : profile) top = std::max(top, p.z());
    stride.clearance = top;
  }
}

void StreamPipeline::end_bout(EventSink& sink) {
  if (!bout_open_) return;
  bout_open_ = false;
  if (bout_.strides == 0) return;
  BoutResult b;
  b.stream = id_;
  b.bout = bout_.number;
  b.strides = bout_.strides;
  b.valid_strides = bout_.valid;
  b.t_start = bout_.t_start;
  b.t_end = bout_.t_end;
  b.host_start = clock_.map(b.t_start);
  b.host_end = clock_.map(b.t_end);
  b.distance = bout_.distance;
  const double span = bout_.t_end - bout_.t_start;
  // One foot's strides: two steps each, over the bout's whole time.
  b.cadence = span > 0.0 ? 120.0 * static_cast<double>(bout_.strides) / span : 0.0;
  if (bout_.valid > 0) {
    b.stride_length = bout_.distance / static_cast<double>(bout_.valid);
    b.stride_time = bout_.time / static_cast<double>(bout_.valid);
    b.speed = bout_.time > 0.0 ? bout_.distance / bout_.time : 0.0;
  }
  ++counters_.bouts;
  sink.emit(b);
}

}  // namespace gaitd::core
