#pragma once
// Shared by estimators.cpp, noise.cpp and ofi_search.cpp; not part of the public interface.
#include <array>
#include <cmath>
#include <cstddef>
#include <span>

#include "core/estimate/estimators.hpp"
#include "core/estimate/rest_context.hpp"
#include "core/numeric/rest_padded_filter.hpp"

namespace gaitd::core::detail {

// Doubles of EstimatorWorkspace::buf_ per sample of capacity: two 3-lane buffers and the blend weights.
inline constexpr std::size_t kWorkspacePerSample = 7;

struct WorkspaceView {
  double* lanes_a;  // 3·capacity
  double* lanes_b;  // 3·capacity
  double* blend;    // capacity
};

inline WorkspaceView view(EstimatorWorkspace& ws) {
  double* base = ws.buf_.data();
  return {base, base + 3 * ws.capacity_, base + 6 * ws.capacity_};
}

// The argument checks estimate() and method_weights() share (estimators.hpp documents them).
Expected<void> validate(Method method, std::size_t n, const EstimatorParams& params);

// The filter for (fc, fs), rebuilt only when the key changes.
Expected<void> ensure_filter(RestPaddedFilter& cache, double fc, double fs);

// The means of the two rest windows (RestWindows below) of the segment a, per axis: its first and last
// `rest` samples (1 ≤ rest ≤ a.size()), each pooled with the rest context on its side (DDI's a_s and
// a_e; OFI's padding levels; the clipped-impact repair's drift).
struct RestLevels {
  std::array<double, 3> start{}, end{};
};
RestLevels rest_levels(std::span<const Vec3> a, std::size_t rest, const RestContext& context);

// The two rest windows of DDI and OFI (METHODS.md, DDI), in sample indices of the segment (a[0] is
// index 0; context samples before it are negative): the start window is the rest_context.before
// samples and the first n, the end window the last n and the rest_context.after samples.
// DDI's drift line goes through the two window means placed at the windows' centres.
struct RestWindows {
  std::size_t start_count = 1;  // P + n
  std::size_t end_count = 1;    // n + Q
  double start_centre = 0.0;    // mean index of the start window
  double inv_span = 0.0;        // 1/(end centre − start centre); 0 when the windows coincide
  // r(k) = (k − c_s)/(c_e − c_s): the drift is a_s·(1 − r) + a_e·r.
  double ramp(std::size_t k) const { return (static_cast<double>(k) - start_centre) * inv_span; }
};

inline RestWindows rest_windows(std::size_t n, std::size_t rest, const RestContext& context) {
  // Index sums in double: exact while (N + Q)² < 2⁵³.
  const double p = static_cast<double>(context.before), q = static_cast<double>(context.after);
  const double r = static_cast<double>(rest), m = static_cast<double>(n);
  RestWindows w;
  w.start_count = context.before + rest;
  w.end_count = rest + context.after;
  // Σ_{k=−P}^{n−1} k and Σ_{k=N−n}^{N+Q−1} k.
  w.start_centre = ((r - 1.0) * r - p * (p + 1.0)) / (2.0 * (p + r));
  const double end_centre = ((m + q - 1.0) * (m + q) - (m - r - 1.0) * (m - r)) / (2.0 * (r + q));
  // The centres coincide only when both windows are the whole segment (n = N, no context): then
  // a_s = a_e and the drift is that constant.
  if (end_centre > w.start_centre) w.inv_span = 1.0 / (end_centre - w.start_centre);
  return w;
}

// σ²·cᵀRc for r[j] = φ^|j| over the weights c(0), …, c(m−1), by the recursion
// p_k = φ·(p_{k−1} + c_{k−1}), cᵀRc = Σ c_k·(c_k + 2p_k); negative rounding is clamped to 0.
template <class Get>
double quadratic_form(std::size_t m, Get&& c, double phi) {
  double p = 0.0, q = 0.0;
  for (std::size_t k = 0; k < m; ++k) {
    const double ck = c(k);
    q += ck * (ck + 2.0 * p);
    p = phi * (p + ck);
  }
  return q > 0.0 ? q : 0.0;
}

// Zok's arctangent blend weight at node k of n: s(t) = atan((2t − T)/(2βT)),
// w = (s(t) − s(0)) / (s(T) − s(0)). With t/T = k/(n−1) the argument is ((2k − (n−1))/(n−1))/(2β),
// written so that the end nodes give exactly ±1/(2β), hence w(0) = 0 and w(T) = 1 exactly.
class BlendCurve {
 public:
  BlendCurve(std::size_t n, double beta)
      : two_beta_(2.0 * beta),
        nm1_(static_cast<double>(n - 1)),
        s0_(std::atan(-1.0 / two_beta_)),
        span_(std::atan(1.0 / two_beta_) - s0_) {}
  double operator()(std::size_t k) const {
    const double ratio = (2.0 * static_cast<double>(k) - nm1_) / nm1_;
    return (std::atan(ratio / two_beta_) - s0_) / span_;
  }

 private:
  double two_beta_, nm1_, s0_, span_;
};

}  // namespace gaitd::core::detail
