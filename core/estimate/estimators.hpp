#pragma once
// The displacement estimators of METHODS.md behind one interface. Each runs per axis on 3-D
// motion acceleration (global frame, gravity removed), from rest (v[0] = d[0] = 0).
// No heap allocation after the Workspace is sized: the pipeline calls this on its hot path.
#include <array>
#include <span>
#include <vector>

#include "core/estimate/method.hpp"
#include "core/estimate/rest_context.hpp"
#include "core/expected.hpp"
#include "core/numeric/rest_padded_filter.hpp"
#include "core/types.hpp"

namespace gaitd::core {

struct EstimatorParams {
  double fs = 0.0;              // Hz
  std::size_t rest_window = 1;  // n: samples of the segment averaged at each end (DDI; OFI padding level), ≥ 1
  // Rest outside the segment that extends the two windows: the start window is rest_context.before
  // samples plus the first n, the end window the last n plus rest_context.after samples.
  RestContext rest_context{};
  double ofi_fc = 0.05;    // Hz, OFI high-pass cut-off (from the calibration search)
  double ofi_close = 0.1;  // blend when |vd(T)| ≤ max(close·max|vd|, allowance)
  double ofi_beta = 0.1;   // arctangent blend steepness
  // OFI, per axis (m/s): the noise allowance of the closure test, 4·σv(T) of the direct-branch
  // velocity (ofi_closure_allowance() in noise.hpp). 0: the tolerance alone decides.
  Vec3 ofi_allowance = Vec3::Zero();
};

struct EstimateResult {
  Vec3 displacement = Vec3::Zero();   // D per axis, m
  std::array<bool, 3> ofi_blended{};  // OFI: blend branch taken, per axis
  bool finite = true;                 // false: input or output not finite (never publish)
};

// Scratch memory for all methods, sized for the longest segment. Reused across calls.
class EstimatorWorkspace {
 public:
  explicit EstimatorWorkspace(std::size_t max_samples = 0) { reserve(max_samples); }
  void reserve(std::size_t max_samples);  // allocates; call off the hot path
  std::size_t capacity() const { return capacity_; }

  // Buffers are public to the estimator implementation only; treat as opaque.
  std::size_t capacity_ = 0;
  std::vector<double> buf_;
  // OFI caches, so that a stream's steady state costs neither the padding set-up (per fc, fs) nor
  // the arctangent blend weights (per N, β) again.
  RestPaddedFilter ofi_filter_{};
  std::size_t blend_n_ = 0;
  double blend_beta_ = 0.0;
};

// The samples an estimate depends on, hence the length of its noise weights (noise.hpp):
// rest_context.before + N + rest_context.after.
std::size_t weight_count(std::size_t n, const EstimatorParams& params);

// DDI and OFI average their rest windows with the rest context (EstimatorParams::rest_context);
// the other methods read the segment's samples alone.
constexpr bool reads_rest_context(Method method) {
  return method == Method::kDdi || method == Method::kOfi;
}

// The per-length set-up estimate() does for a segment of n samples (OFI: the filter for (fc, fs)
// and the blend weights for (n, β)), done ahead, for a caller that knows a segment's length before
// its last sample (Segmenter::ending()): the estimate then costs what a repeated length costs. Does
// nothing for arguments estimate() would refuse; never changes a result.
void prepare_estimate(Method method, std::size_t n, const EstimatorParams& params, EstimatorWorkspace& workspace);

// Errors: kInvalidArgument for N < 2, fs ≤ 0, rest_window < 1 or > N, N > workspace capacity,
// or OFI fc outside (0, fs/2), an OFI allowance < 0 or NaN. Non-finite inputs (or rest-context
// means) give a result with finite = false.
// If profile is non-empty (size N), it receives the displacement profile d[k] per axis.
Expected<EstimateResult> estimate(Method method, std::span<const Vec3> acc, const EstimatorParams& params,
                                  EstimatorWorkspace& workspace, std::span<Vec3> profile = {});

}  // namespace gaitd::core
