#pragma once
// The stage chain of one stream (DESIGN.md §2, HUMAN_MOTION.md): intrinsic calibration (counts → m/s²)
// → orientation (TRIAD on a rest window) → attitude through motion (the gyro, when the stream has one;
// the rest's level otherwise) and gravity removal → segmentation (motion, fixed, marks or gait) → the
// estimators and the noise model → strides and bouts (gait mode). Single-threaded and deterministic:
// the same items in give the same events out, which is what makes a replay bit-identical. Allocates at
// construction and at the first calibration only.
//
// Two attitude paths (docs/METHODS.md "Attitude through the segment"):
// - accelerometer only (no gyro, or attitude.source = "accelerometer"): the orientation found at rest
//   is held (the seed paper's pipeline); a segment whose two rests are tilted apart is flagged rotated;
// - gyro: the attitude is propagated sample by sample (real time: for detection and SAMPLE), re-levelled
//   and its gyro bias re-estimated at every rest; a closing segment is recomputed from its raw samples
//   (kept in a ring): start attitude from its start rest, propagation, the end-rest correction spread
//   over the segment, gravity removed in the global frame.
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "core/attitude/attitude.hpp"
#include "core/attitude/segment_attitude.hpp"
#include "core/calibration/intrinsic.hpp"
#include "core/calibration/orientation.hpp"
#include "core/config.hpp"
#include "core/estimate/estimators.hpp"
#include "core/estimate/impact.hpp"
#include "core/estimate/noise.hpp"
#include "core/pipeline/events.hpp"
#include "core/pipeline/stream_seed.hpp"
#include "core/segment/gait_segmenter.hpp"
#include "core/segment/segmenter.hpp"
#include "core/segment/still_detector.hpp"
#include "core/sensor.hpp"
#include "core/timing/clock_map.hpp"

namespace gaitd::core {

class EventSink {
 public:
  virtual ~EventSink() = default;
  virtual void emit(const PipelineEvent& event) = 0;
};

struct StreamCounters {
  std::uint64_t samples = 0;
  std::uint64_t rejected = 0;   // non-finite samples dropped
  std::uint64_t lost = 0;       // device-reported losses (lost_before)
  std::uint64_t segments = 0;   // DISTANCE events emitted
  std::uint64_t discarded = 0;  // candidate segments discarded as noise (gait: shorter than min_stride_m)
  std::uint64_t calibrations = 0;
  std::uint64_t calibration_refusals = 0;  // windows not at rest
  std::uint64_t bouts = 0;                 // BOUT events emitted (gait mode)
  std::uint64_t computed_ahead = 0;        // closes whose results were computed before their closing sample
};

class StreamPipeline {
 public:
  // Fails (kInvalidArgument) on an unusable stream description (rate ≤ 0, bad calibration).
  static Expected<std::unique_ptr<StreamPipeline>> create(StreamId id, const StreamInfo& info,
                                                          const PipelineConfig& config);

  void process(const StreamItem& item, EventSink& sink);
  void process_sample(const RawSample& sample, EventSink& sink);
  void process_command(const StreamCommand& command, EventSink& sink);

  // SAMPLE output: every `decimation`-th calibrated sample (0 = off). Set by the host thread only
  // between process() calls (the engine forwards it through its control path).
  void set_sample_decimation(std::uint32_t decimation) { sample_decimation_ = decimation; }

  // Offline analysis: called for every closed segment with the exact motion acceleration and the
  // estimator parameters the results were computed from (so profiles can be recomputed). Not used
  // by the daemon's hot path.
  using SegmentObserver =
      std::function<void(const SegmentResult&, std::span<const Vec3> acc, const EstimatorParams& params)>;
  void set_segment_observer(SegmentObserver observer) { observer_ = std::move(observer); }

  // Capture state (issue 13; proto/CAPTURE.md `stream_state`): what this pipeline knows after the
  // samples so far, and the reverse — a pipeline that resumes from it (a replay of a capture started
  // mid-stream). seed() forgets what the samples before it built (a replay feeds a few bytes recorded
  // before the snapshot point) and takes the seed's calibration, attitude, OFI cut-off and segment
  // numbering; a seed taken inside a segment opens one at the next sample, flagged start_unseen (its
  // start rest is not in the capture) and ended on stillness alone. An uncalibrated seed changes
  // nothing: the stream calibrates from a rest as without one.
  StreamSeed snapshot() const;
  void seed(const StreamSeed& seed, EventSink& sink);

  const StreamCounters& counters() const { return counters_; }
  const StreamInfo& info() const { return info_; }
  bool calibrated() const { return calibrated_; }
  // The attitude is followed by the gyro (decided at the first calibration).
  bool attitude_tracked() const { return gyro_path_; }
  std::optional<double> ofi_fc() const { return ofi_fc_; }
  // Whether a sample soon may close a segment, so that its DISTANCE should not wait: in motion mode
  // from a while before a segment can close until it does (Segmenter::may_close_soon(), at least
  // half of margin_s + 10 ms ahead of a close); always in the fixed, marks and gait modes, whose
  // segments close on a sample nobody can foresee; never before the orientation calibration.
  bool closing_soon() const;
  // Gait mode computes a stride's results on the first sample that knows its shape and publishes them
  // on the closing sample (prepare_stride()); off, every close is computed on its closing sample. The
  // results are the same either way (test_human_motion checks it); the switch is for that check and
  // for the benchmarks' A/B.
  void set_compute_ahead(bool on) {
    compute_ahead_ = on;
    forget_ahead();
  }

 private:
  // What the ring keeps of every sample.
  struct RingSample {
    double t = 0.0;
    Vec3 f = Vec3::Zero();  // specific force, m/s², sensor frame
    Vec3 w = Vec3::Zero();  // rad/s
    Vec3 m = Vec3::Zero();
    Quat q = Quat::Identity();  // the real-time attitude after this sample (gyro path)
    std::uint32_t lost_before = 0;
    std::uint8_t bits = 0;  // kRing* below
  };
  static constexpr std::uint8_t kRingGyro = kSegmentGyro, kRingMag = kSegmentMag;
  static constexpr std::uint8_t kRingSaturated = 1u << 2, kRingGyroSaturated = 1u << 3;

  // A segment as the estimators take it: its motion acceleration and the rest around it.
  struct SegmentInput {
    std::span<const Vec3> acc;
    std::size_t rest_window = 1;
    RestContext context;
    Mat3 rotation = Mat3::Identity();  // sensor → global at the start, for the noise of each global axis
  };

  StreamPipeline(StreamId id, const StreamInfo& info, const PipelineConfig& config, IntrinsicCalibrator acc_cal,
                 IntrinsicCalibrator mag_cal, IntrinsicCalibrator gyro_cal);
  RingSample& slot(std::uint64_t index) { return ring_[index % ring_.size()]; }
  const RingSample& slot(std::uint64_t index) const { return ring_[index % ring_.size()]; }
  // The first calibration may ask for the samples of its window to be run again (re-fed).
  std::optional<std::uint64_t> feed_calibration(const CalibratedSample& s, std::uint64_t index, EventSink& sink);
  void finish_calibration(const OrientationResult& orientation, double t, EventSink& sink);
  void allocate_recompute();  // the ring copies a closing segment is recomputed in (gyro path, gait)
  double rest_limit(const RestStatistics& rest) const;
  void advance(std::uint64_t index, EventSink& sink, SampleEvent* sample_event);
  void advance_motion(std::uint64_t index, const Vec3& acc, double gyro_dev, EventSink& sink);
  void advance_gait(std::uint64_t index, const Vec3& acc, EventSink& sink);
  // At rest: the real-time attitude levelled from the mean over the last `window` samples, its heading
  // drawn towards a trusted magnetometer's.
  void rest_update(std::uint64_t index, std::size_t window);
  void add_to_bias(const Vec3& w);
  // What publishing a segment does to the real-time path: the attitude takes the end rest's
  // correction, the accelerometer bias the segment's estimate of it.
  struct CloseEffects {
    std::optional<Quat> correction;
    std::optional<Vec3> acc_bias;
  };
  void handle_closed(const ClosedSegment& segment, EventSink& sink);
  bool compute_segment(const ClosedSegment& segment, SegmentResult& result, SegmentInput& input,
                       CloseEffects& effects, EventSink* sink);
  void apply(const CloseEffects& effects);
  void prepare_stride(const ClosedSegment& shape);
  bool ahead_matches(const ClosedSegment& segment) const;
  // The rest context of a segment that the ring still holds (nullopt: its samples are not all there).
  struct RingContext {
    std::size_t before = 0, after = 0;
  };
  std::optional<RingContext> ring_context(const ClosedSegment& segment) const;
  void forget_ahead() { ahead_.tried = ahead_.ready = false; }
  // Recomputes the closed segment's motion acceleration from the ring (gyro path, gait mode) into
  // seg_acc_; adds the quality flags only the raw samples show. False when it cannot (then the
  // segment is published flagged no_gyro with the real-time acceleration, if any).
  bool recompute(const ClosedSegment& segment, SegmentResult& result, SegmentInput& input, CloseEffects& effects);
  void estimate_segment(const SegmentInput& input, SegmentResult& result);
  void fill_stride(const SegmentInput& input, SegmentResult& result);
  void end_bout(EventSink& sink);
  EstimatorParams segment_params(std::size_t rest_window, const RestContext& context) const;
  void prepare_segment(const SegmentShape& shape);

  StreamId id_;
  StreamInfo info_;
  PipelineConfig config_;
  double fs_;
  IntrinsicCalibrator acc_cal_, mag_cal_, gyro_cal_;

  // Orientation calibration window (ring of calib_window_s samples) and its running sums, from which a
  // motion onset before the window is full is seen (calib_min_window_s).
  std::vector<CalibratedSample> window_;
  std::size_t window_fill_ = 0;
  std::size_t window_head_ = 0;
  std::size_t window_min_ = 8;
  std::vector<CalibratedSample> window_linear_;
  Vec3 window_sum_ = Vec3::Zero(), window_sq_ = Vec3::Zero();
  Vec3 window_gyro_sum_ = Vec3::Zero(), window_gyro_sq_ = Vec3::Zero();
  std::size_t window_gyro_ = 0;
  bool calibrated_ = false;
  bool recalibrate_ = false;
  OrientationResult orientation_;
  Vec3 sigma_ = Vec3::Zero();
  Vec3 phi_ = Vec3::Zero();

  // Every sample since the stream began, the latest ring_.size() of them.
  std::vector<RingSample> ring_;
  std::uint64_t next_index_ = 0;

  // Attitude (gyro path).
  bool gyro_path_ = false;
  Quat attitude_ = Quat::Identity();  // real time, sensor → global
  Vec3 bias_ = Vec3::Zero();
  Vec3 bias_sum_ = Vec3::Zero();
  double bias_weight_ = 0.0;
  double bias_decay_ = 1.0;  // per sample, exp(−h/bias_tau_s)
  Vec3 gyro_sigma_ = Vec3::Zero();
  Vec3 acc_bias_ = Vec3::Zero();  // accelerometer bias, sensor frame: from the last segment that measured it
  double gravity_ = 0.0;  // g of the segment being estimated (its start rest's |f|, gyro path)
  Vec3 velocity_ = Vec3::Zero();  // gait mode: real-time velocity since the last stance
  std::size_t shoe_run_ = 0;      // gait mode: consecutive samples the SHOE test found still
  std::size_t gyro_still_run_ = 0;  // motion mode: consecutive samples whose rates are within still_sigma
  bool attitude_suspect_ = false;   // a gyro reading was missing since the last rest re-levelled the attitude
  Quat levelled_ = Quat::Identity();  // attitude_ when a rest last levelled it
  std::size_t stance_certain_n_ = 1;
  bool have_rate_ = false;
  double last_gyro_dev_ = 0.0;
  Vec3 last_rate_ = Vec3::Zero();
  double last_rate_t_ = 0.0;
  MagneticReference magnetic_;
  std::size_t level_n_ = 1;  // samples of a rest that re-level the attitude
  double gyro_saturation_ = 0.0;

  std::optional<Segmenter> segmenter_;
  std::optional<GaitSegmenter> gait_;
  std::optional<StillDetector> still_;
  std::uint32_t segment_number_ = 0;
  std::uint32_t prepared_segment_ = 0;  // the last segment prepare_segment() ran for at ending()
  std::uint32_t prepared_long_ = 0;     // the last segment it ran for at too_long_ahead()
  // prepare_segment()'s estimates of the methods that do not read the rest context.
  struct EarlyEstimate {
    bool ready = false;
    EstimateResult estimate;
    double noise = 0.0;
  };
  std::array<EarlyEstimate, kMethodCount> early_{};
  std::optional<double> ofi_fc_;
  bool ofi_search_pending_ = true;
  bool ofi_closed_ = true;
  EstimatorWorkspace workspace_;
  NoiseWeightCache noise_cache_;
  std::vector<double> noise_scratch_;

  // A closing segment recomputed from the ring: contiguous copies, its attitudes and acceleration.
  std::vector<double> seg_t_;
  std::vector<Vec3> seg_f_, seg_w_, seg_m_, seg_acc_, profile_;
  std::vector<std::uint8_t> seg_bits_;
  std::vector<std::uint8_t> seg_clip_;  // gait: the stride's clipped samples
  std::vector<Quat> seg_q_;

  // Gait mode: a stride computed ahead of its closing sample (prepare_stride()), for `shape`.
  struct AheadStride {
    bool tried = false;  // for shape and segment (ready: and computed)
    bool ready = false;
    std::uint32_t segment = 0;
    ClosedSegment shape;
    SegmentResult result;
    SegmentInput input;
    CloseEffects effects;
    EstimatorParams params;
  } ahead_;
  bool compute_ahead_ = true;

  // Gait mode: the bout in progress.
  struct Bout {
    std::uint32_t number = 0;
    std::uint32_t strides = 0, valid = 0;
    double t_start = 0.0, t_end = 0.0;
    double distance = 0.0, time = 0.0;
  } bout_;
  bool bout_open_ = false;

  double last_t_ = 0.0;
  bool counts_ = false;            // samples arrive in raw counts (intrinsic calibration applied here)
  double saturation_level_ = 0.0;  // |a| ≥ this on any axis → saturated
  std::uint32_t sample_decimation_ = 0;
  std::uint64_t sample_index_ = 0;
  StreamCounters counters_;
  ClockMap clock_;  // device → host time of this stream, fed by every sample
  SegmentObserver observer_;
  EstimatorParams last_params_;
};

}  // namespace gaitd::core
