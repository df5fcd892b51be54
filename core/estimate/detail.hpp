#pragma once
// Shared by estimators.cpp, noise.cpp and ofi_search.cpp; not part of the public interface.
#include <cmath>
#include <cstddef>
#include <span>

#include "core/estimate/estimators.hpp"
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
