#pragma once
// The motion study (seed §4.2): Table 2 experiments 1–8, N strokes per experiment and sensor; each
// segment matched to its ground-truth stroke, signed errors (Tables A2–A7 analogue: RMS, mean and
// SD), mean acceleration peaks in the motion direction (Table 5 analogue), quality flags, and the
// profiles and envelopes of Figures 7 and 8.
#include <cstddef>
#include <vector>

#include "core/expected.hpp"
#include "core/result.hpp"
#include "core/sim/scenario.hpp"
#include "daemon/study/reproduce.hpp"

namespace gaitd::study {

// Fills result.motion, traces, envelopes and notes.
Expected<void> run_motion(const ReproduceOptions& options, Reproduction& result, const Progress& progress);

// A segment and the stroke instance it measured: scenario.strokes()[stroke] in period `cycle`.
struct Match {
  std::size_t segment = 0;
  std::size_t stroke = 0;  // index in scenario.strokes()
  long cycle = 0;
};

// Stream time and scenario time differ by the emulator's start-up; find the offset δ that lines the
// segment onsets up with the ground-truth onsets (each repeats with the scenario period), then match
// each segment to one stroke instance (k, cycle).
std::vector<Match> match_segments(const std::vector<core::SegmentResult>& results, const core::sim::Scenario& scenario,
                                  double margin, std::size_t* spurious, double* delta_out);

}  // namespace gaitd::study
