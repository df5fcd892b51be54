#pragma once
// Gait mode: a heel strike the accelerometer clipped (a stride flagged impact_clipped, docs/METHODS.md
// "Clipped impacts"). The clipped samples read less than the impact's acceleration, so the stride's
// velocity does not return to zero at the next stance; every method would remove the residue as a
// drift spread over the whole stride (MSI: uniformly), which puts the error of a 10–50 ms event into
// the displacement — mostly the vertical, by centimetres. The residue beyond the rest levels' drift
// (DDI's line) is put back where it was lost: in equal parts at the clipped samples.
#include <cstdint>
#include <span>

#include "core/estimate/rest_context.hpp"
#include "core/types.hpp"

namespace gaitd::core {

// acc: the stride's motion acceleration (global frame), repaired in place; clipped[k] != 0 for a
// clipped sample (acc.size() entries); rest_window and context as EstimatorParams carries them.
// Only interior samples (0 < k < N−1) take a share. Returns the velocity put back (m/s, per axis;
// zero when no interior sample is clipped, N < 3 or fs is unusable).
Vec3 restore_clipped_velocity(std::span<Vec3> acc, std::span<const std::uint8_t> clipped, double fs,
                              std::size_t rest_window, const RestContext& context);

}  // namespace gaitd::core
