#pragma once
// OFI optimal cut-off search (METHODS.md OFI step 2), run once per stream on a calibration segment.
#include <span>

#include "core/config.hpp"
#include "core/estimate/estimators.hpp"

namespace gaitd::core {

struct OfiSearchResult {
  double fc = 0.0;      // Hz, chosen cut-off
  bool closed = false;  // false: no candidate closed; fc is the cap, flag not_closed
  double cap = 0.0;     // Hz, 0.1 / T_cal (bounded by fc_max)
};

// acc: the calibration segment (global frame); axis: the configured axis; sigma/phi: measured rest
// noise of that axis component (for σv(T)); rest_window: the DDI/OFI rest window n; context: the
// rest outside the segment that extends the windows (EstimatorParams::rest_context).
Expected<OfiSearchResult> ofi_search(std::span<const Vec3> acc, double fs, Axis axis, std::size_t rest_window,
                                     const OfiConfig& config, double sigma, double phi, EstimatorWorkspace& workspace,
                                     const RestContext& context = {});

}  // namespace gaitd::core
