#include "core/segment/gait_segmenter.hpp"

#include <algorithm>
#include <cmath>

#include "core/result.hpp"

namespace gaitd::core {
namespace {

std::size_t samples_for(double seconds, double fs, std::size_t at_least) {
  const double n = std::round(seconds * fs);
  if (!(n > static_cast<double>(at_least))) return at_least;
  return n >= static_cast<double>(Segmenter::kMaxCapacity) ? Segmenter::kMaxCapacity : static_cast<std::size_t>(n);
}

}  // namespace

GaitSegmenter::GaitSegmenter(const GaitConfig& config, double fs) : config_(config) {
  usable_ = std::isfinite(fs) && fs > 0.0;
  if (!usable_) return;
  h_ = 1.0 / fs;
  min_stance_n_ = samples_for(config.min_stance_s, fs, 1);
  half_max_n_ = samples_for(config.max_half_stance_s, fs, 1);
  min_swing_n_ = samples_for(config.min_swing_s, fs, 1);
  bout_gap_n_ = samples_for(config.bout_gap_s, fs, 2 * half_max_n_ + 2);
  capacity_ = samples_for(config.max_stride_s, fs, 2) + 1;
}

double GaitSegmenter::time_of(std::uint64_t index) const {
  return t_stance_start_ + static_cast<double>(index - stance_start_) * h_;
}

void GaitSegmenter::open_at(std::uint64_t first, std::size_t stance_in, std::size_t before) {
  open_ = true;
  first_ = first;
  t_first_ = time_of(first);
  stance_in_start_ = stance_in;
  context_before_ = before;
  bout_open_ = true;
}

ClosedSegment GaitSegmenter::shape_at(std::uint64_t last, double t_last, std::size_t stance_in, std::size_t after,
                                     std::uint32_t quality) const {
  ClosedSegment shape;
  shape.samples = static_cast<std::size_t>(last - first_ + 1);
  shape.first_index = first_;
  shape.t_start = t_first_;
  shape.t_end = t_last;
  shape.quality = quality;
  shape.rest_window = std::max<std::size_t>(1, std::min({stance_in_start_, stance_in, shape.samples}));
  shape.context.before = context_before_;
  shape.context.after = after;
  return shape;
}

SegmentEvent GaitSegmenter::close_at(std::uint64_t last, double t_last, std::size_t stance_in, std::size_t after,
                                     std::uint32_t quality) {
  open_ = false;
  closed_ = shape_at(last, t_last, stance_in, after, quality);
  return SegmentEvent::kClosed;
}

std::optional<GaitSegmenter::StanceSpan> GaitSegmenter::stance_span() const {
  const std::size_t length = static_cast<std::size_t>(last_still_ - stance_start_ + 1);
  if (length < min_stance_n_) return std::nullopt;  // too short: part of the swing
  // The stance's reference span: its core (still within the gyro's noise) if it has one, else the run.
  StanceSpan s;
  s.start = has_core_ ? core_first_ : stance_start_;
  s.end = has_core_ ? core_last_ : last_still_;
  const auto span = static_cast<std::size_t>(s.end - s.start + 1);
  // Its middle, or half_max_n_ from each end of a long one (whose close already happened).
  const bool long_stance = span > 2 * half_max_n_ + 1;
  s.mid_close = long_stance ? s.start + half_max_n_ : s.start + (span - 1) / 2;
  s.mid_open = long_stance ? s.end - half_max_n_ : s.mid_close;
  return s;
}

ClosedSegment GaitSegmenter::stride_to(const StanceSpan& s) const {
  const auto in_end = static_cast<std::size_t>(s.mid_close - s.start + 1);
  const auto after = std::min<std::size_t>(static_cast<std::size_t>(s.end - s.mid_close), half_max_n_);
  return shape_at(s.mid_close, time_of(s.mid_close), in_end, after, 0);
}

std::optional<ClosedSegment> GaitSegmenter::ending() const {
  if (!usable_ || !open_ || stance_closed_stride_ || !stance_open_) return std::nullopt;
  if (nonstill_ == 0) {
    // Still standing: once the reference span holds 2·half_max_n_ + 1 samples, the stride ends at its
    // start + half_max_n_ with half_max_n_ samples of rest after, whether the stance ends now
    // (end_stance()) or goes on (the standing close, on the next still sample).
    const std::uint64_t start = has_core_ ? core_first_ : stance_start_;
    const auto span = static_cast<std::size_t>((has_core_ ? core_last_ : last_still_) - start + 1);
    if (span < 2 * half_max_n_ + 1) return std::nullopt;
  }
  const auto span = stance_span();
  if (!span) return std::nullopt;
  return stride_to(*span);
}

SegmentEvent GaitSegmenter::end_stance() {
  stance_open_ = false;
  const auto span = stance_span();
  if (!span) return SegmentEvent::kNone;
  SegmentEvent event = SegmentEvent::kNone;
  if (open_ && !stance_closed_stride_) {
    open_ = false;
    closed_ = stride_to(*span);
    event = SegmentEvent::kClosed;
  }
  open_at(span->mid_open, static_cast<std::size_t>(span->end - span->mid_open + 1),
          std::min<std::size_t>(static_cast<std::size_t>(span->mid_open - span->start), half_max_n_));
  if (event == SegmentEvent::kClosed) {
    opened_pending_ = true;
    return event;
  }
  return SegmentEvent::kOpened;
}

SegmentEvent GaitSegmenter::push(const GaitSample& s) {
  closed_ = ClosedSegment{};
  bout_ended_ = false;
  opened_pending_ = false;
  if (!usable_) return SegmentEvent::kNone;
  SegmentEvent event = SegmentEvent::kNone;
  // Samples lost: the samples either side are not one stance.
  if (s.lost_before > 0 && stance_open_) {
    nonstill_ = min_swing_n_;
    event = end_stance();
  }
  if (s.still) {
    if (!stance_open_) {
      stance_open_ = true;
      stance_start_ = s.index;
      t_stance_start_ = s.t;
      still_run_ = 0;
      stance_closed_stride_ = false;
      has_core_ = false;
    }
    last_still_ = s.index;
    t_last_still_ = s.t;
    nonstill_ = 0;
    ++still_run_;
    if (s.core) {
      if (!has_core_) core_first_ = s.index;
      core_last_ = s.index;
      has_core_ = true;
    }
    const auto length = static_cast<std::size_t>(last_still_ - stance_start_ + 1);
    const std::uint64_t ref_start = has_core_ ? core_first_ : stance_start_;
    const auto ref_length = static_cast<std::size_t>((has_core_ ? core_last_ : last_still_) - ref_start + 1);
    if (open_ && !stance_closed_stride_ && length >= min_stance_n_ && ref_length >= 2 * half_max_n_ + 2) {
      // Standing: the stride ends half_max_n_ into the stance; its rest after is the next half_max_n_.
      event = close_at(ref_start + half_max_n_, time_of(ref_start + half_max_n_), half_max_n_ + 1, half_max_n_, 0);
      stance_closed_stride_ = true;
    }
    if (bout_open_ && !open_ && length >= bout_gap_n_) {
      bout_open_ = false;
      bout_ended_ = true;
    }
  } else {
    ++nonstill_;
    still_run_ = 0;
    if (stance_open_ && nonstill_ >= min_swing_n_) {
      const SegmentEvent e = end_stance();
      if (e != SegmentEvent::kNone) event = e;
    }
  }
  t_last_ = s.t;
  last_index_ = s.index;
  if (open_ && event == SegmentEvent::kNone && s.index - first_ + 1 >= capacity_) {
    // No stance for max_stride_s: one was missed (or the walker runs, shuffles): do not publish it as one
    // stride. The next stance opens the next.
    event = close_at(s.index, s.t, 0, 0, kQualityTooLong);
  }
  return event;
}

SegmentEvent GaitSegmenter::flush_lost() {
  closed_ = ClosedSegment{};
  bout_ended_ = bout_open_;
  bout_open_ = false;
  opened_pending_ = false;
  SegmentEvent event = SegmentEvent::kNone;
  if (open_) {
    if (last_index_ > first_) {
      event = close_at(last_index_, t_last_, 0, 0, kQualityDeviceLost);
    } else {
      open_ = false;
      event = SegmentEvent::kDiscarded;
    }
  }
  stance_open_ = false;
  nonstill_ = 0;
  still_run_ = 0;
  return event;
}

}  // namespace gaitd::core
