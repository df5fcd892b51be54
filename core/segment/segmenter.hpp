#pragma once
// Segmentation (METHODS.md "Segmentation"): motion (onset − margin … end + margin, where "ended"
// needs stillness and the velocity back near zero), fixed windows, or between marks. Holds the
// samples of the open segment in a buffer sized at construction; push() never allocates.
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "core/config.hpp"
#include "core/types.hpp"

namespace gaitd::core {

// A gravity-free sample in the global frame, plus what quality flags need.
struct MotionSample {
  double t = 0.0;
  Vec3 acc = Vec3::Zero();        // motion acceleration, global frame, m/s²
  std::uint32_t lost_before = 0;  // samples lost just before this one
  bool saturated = false;         // raw reading within saturation_fraction of the range
};

enum class SegmentEvent : std::uint8_t { kNone, kOpened, kClosed, kDiscarded };

struct ClosedSegment {
  std::span<const Vec3> acc;      // contiguous, valid until the next push()
  double t_start = 0.0;
  double t_end = 0.0;
  std::uint32_t quality = 0;      // QualityFlag bits set by segmentation (gap, saturated, too_long, not_at_rest)
  std::uint32_t lost_samples = 0;
  std::size_t rest_window = 1;    // n for DDI/OFI: margin (motion) or 10 % (fixed, marks), or ddi_window_s
};

class Segmenter {
 public:
  // sigma: rest noise of the motion acceleration norm's components (m/s², from calibration).
  Segmenter(const SegmentationConfig& config, std::optional<double> ddi_window_s, double fs, double sigma);

  SegmentEvent push(const MotionSample& sample);
  // After push() returned kClosed: the segment. Otherwise empty.
  const ClosedSegment& closed() const { return closed_; }
  // Time of onset − margin of the segment that push() reported kOpened.
  double opened_at() const { return opened_at_; }
  // marks mode: a mark at device time t closes the running segment and opens the next.
  void mark(double t);
  // The stream lost its device: an open segment is closed with kQualityDeviceLost on next push or flush.
  SegmentEvent flush_lost();
  bool in_segment() const { return in_segment_; }
  void set_sigma(double sigma);  // after a re-calibration

 private:
  // Implementation state (free to change).
  SegmentationConfig config_;
  std::optional<double> ddi_window_s_;
  double fs_ = 0.0;
  double sigma_ = 0.0;
  bool in_segment_ = false;
  double opened_at_ = 0.0;
  ClosedSegment closed_;
  std::vector<Vec3> buffer_;
  std::vector<unsigned char> flags_;
};

}  // namespace gaitd::core
