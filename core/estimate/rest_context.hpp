#pragma once
// Rest just outside a segment, which DDI and OFI average together with the segment's own rest
// windows (METHODS.md, DDI). Motion segmentation knows it: the stream was still before the onset,
// and the segmenter stays open a little after the end to collect more (docs/SEGMENTATION.md). It
// travels as counts and per-axis means, so that a segment's estimates are reproducible from its
// own samples and its EstimatorParams alone.
#include <cstddef>

#include "core/types.hpp"

namespace gaitd::core {

struct RestContext {
  std::size_t before = 0;           // rest samples immediately preceding the segment's first sample
  Vec3 before_mean = Vec3::Zero();  // their mean per axis (same frame as the segment)
  std::size_t after = 0;            // rest samples immediately following its last sample
  Vec3 after_mean = Vec3::Zero();

  bool operator==(const RestContext&) const = default;
};

}  // namespace gaitd::core
