#pragma once
// Gait mode (HUMAN_MOTION.md §5, docs/SEGMENTATION.md "Gait mode"): one segment per stride of a
// foot-mounted sensor, from mid-stance to mid-stance. Works on still decisions (StillDetector, already
// aligned with their sample) and sample indices only: the caller keeps the samples (StreamPipeline's
// ring) and computes the stride's motion acceleration when it closes.
//
// A stance is a run of still samples at least min_stance_s long; motion shorter than min_swing_s
// between still samples does not end it (a noise tail, a weight shift). Its reference span is its core
// (GaitSample::core) when it has one, else the run. A stride opens at the middle of a stance's span
// and closes at the middle of the next; a stride takes at most max_half_stance_s of a stance
// at either end, so a long stance (standing) closes the stride max_half_stance_s after the stance
// began — without waiting for the walker to go on — and the next stride opens max_half_stance_s
// before the stance ends. The rest of each stance outside the stride is its rest context (counts
// only), and the stride's rest window n (DDI, OFI, the attitude's level windows) is the shorter of its
// two stance halves. A stride longer than max_stride_s (a stance was missed) is closed too_long; the
// next opens at the next stance. A stance longer than bout_gap_s ends the bout (bout_ended()). A gap
// (lost samples) ends a stance. Quality flags set here: too_long, device_lost; the caller, which has the
// samples, adds gap and saturated for exactly the stride's span.
#include <cstdint>
#include <optional>

#include "core/config.hpp"
#include "core/segment/segmenter.hpp"

namespace gaitd::core {

struct GaitSample {
  std::uint64_t index = 0;  // consecutive per stream
  double t = 0.0;
  bool still = false;
  // Still within the gyro's own noise (or a rate floor): a stance's core, where the foot is flat. The
  // stride's middle and rest windows are taken in the core when a stance has one (the still test lets
  // the last of the heel-to-flat roll through), in the whole still run otherwise.
  bool core = false;
  std::uint32_t lost_before = 0;
  bool saturated = false;
};

class GaitSegmenter {
 public:
  // An unusable fs (≤ 0, not finite) makes every push() a no-op.
  GaitSegmenter(const GaitConfig& config, double fs);

  // kOpened when a stride opens, kClosed when one closes (closed() then describes it; a sample can
  // close a stride and open the next: kClosed is returned and opened_pending() is true).
  SegmentEvent push(const GaitSample& sample);
  const ClosedSegment& closed() const { return closed_; }
  // After a kClosed push: the next stride opened on the same sample (the stance's middle).
  bool opened_pending() const { return opened_pending_; }
  double opened_at() const { return t_first_; }
  // The index of the open stride's first sample (valid while in_segment()).
  std::uint64_t first_index() const { return first_; }
  // A stride may close soon: one is open and a stance has begun (its end closes the stride), or it is
  // about to reach max_stride_s. The caller then hands on its results without delay.
  bool may_close_soon() const { return open_ && (stance_open_ || last_index_ + 1 - first_ + min_swing_n_ >= capacity_); }
  // Forget the current stance (the still detector restarted after a gap).
  void break_stance() {
    stance_open_ = false;
    nonstill_ = 0;
  }
  bool in_segment() const { return open_; }
  // The stride the current stance closes if it has ended: from the stance's first non-still sample on
  // (its last still sample is then known, unless it resumes), or one sample before a standing close,
  // until the close, which is the same as long as nothing else changes. The caller computes the
  // stride's results ahead with it, so that the closing sample has only to publish them.
  std::optional<ClosedSegment> ending() const;
  // The last push() ended a bout (a stance reached bout_gap_s after at least one stride of the bout).
  bool bout_ended() const { return bout_ended_; }
  // The device was lost: an open stride is closed with device_lost (kClosed), an open bout ends.
  SegmentEvent flush_lost();

  std::size_t capacity() const { return capacity_; }
  // The most rest-context samples a stride carries (before + after).
  std::size_t max_context() const { return 2 * half_max_n_; }
  // Consecutive still samples (within the current stance) up to the last push.
  std::size_t still_run() const { return stance_open_ && nonstill_ == 0 ? still_run_ : 0; }

 private:
  // The reference span of the stance that ends at last_still_, its middle(s); nullopt if too short.
  struct StanceSpan {
    std::uint64_t start = 0, end = 0, mid_close = 0, mid_open = 0;
  };
  std::optional<StanceSpan> stance_span() const;
  ClosedSegment stride_to(const StanceSpan& span) const;  // the open stride, closed at the span's middle
  ClosedSegment shape_at(std::uint64_t last, double t_last, std::size_t stance_in, std::size_t after,
                         std::uint32_t quality) const;
  void open_at(std::uint64_t first, std::size_t stance_in, std::size_t before);
  SegmentEvent close_at(std::uint64_t last, double t_last, std::size_t stance_in, std::size_t after,
                        std::uint32_t quality);
  SegmentEvent end_stance();
  double time_of(std::uint64_t index) const;  // within the latest stance (no gap inside one)

  GaitConfig config_;
  bool usable_ = false;
  double h_ = 0.0;
  std::size_t min_stance_n_ = 1, half_max_n_ = 1, min_swing_n_ = 1, bout_gap_n_ = 1;
  std::size_t capacity_ = 0;

  // The current stance (still run, blips shorter than min_swing_n_ absorbed).
  bool stance_open_ = false;
  std::uint64_t stance_start_ = 0, last_still_ = 0;
  double t_stance_start_ = 0.0, t_last_still_ = 0.0;
  std::size_t nonstill_ = 0, still_run_ = 0;
  bool stance_closed_stride_ = false;  // a long stance already closed the stride it ends
  bool has_core_ = false;
  std::uint64_t core_first_ = 0, core_last_ = 0;

  // The open stride.
  bool open_ = false;
  std::uint64_t first_ = 0;
  double t_first_ = 0.0;
  std::size_t stance_in_start_ = 0;  // samples of the opening stance inside the stride
  std::size_t context_before_ = 0;

  bool bout_open_ = false, bout_ended_ = false, opened_pending_ = false;
  ClosedSegment closed_;
  double t_last_ = 0.0;
  std::uint64_t last_index_ = 0;
};

}  // namespace gaitd::core
