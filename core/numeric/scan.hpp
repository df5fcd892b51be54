#pragma once
// Inline kernels behind integrate.hpp, shared with the estimators. They run `kLanes` independent
// signals side by side (the three axes of a segment): the cumulative sums are serial dependency
// chains, so interleaving independent lanes is what keeps the FP pipelines busy.
//
// Accessors instead of pointers: the estimators read Eigen Vec3 samples, reversed views and
// weighted views through the same loops without materialising copies.
//   y(j, l)           -> sample j of lane l
//   emit(j, l, value) -> receives the cumulative value at node j ≥ 1 (node 0 is 0 by definition)
#include <array>
#include <cstddef>

namespace gaitd::core::scan {

template <std::size_t kLanes>
using LaneArray = std::array<double, kLanes>;

// Cumulative trapezoid (METHODS.md "Notation"). Returns the last cumulative value per lane.
template <std::size_t kLanes, class Get, class Emit>
inline LaneArray<kLanes> trapezoid(std::size_t n, double h, Get&& y, Emit&& emit) {
  LaneArray<kLanes> acc{};
  const double half = 0.5 * h;
  for (std::size_t k = 1; k < n; ++k) {
    for (std::size_t l = 0; l < kLanes; ++l) {
      acc[l] += half * (y(k - 1, l) + y(k, l));
      emit(k, l, acc[l]);
    }
  }
  return acc;
}

// Cumulative Simpson, the SciPy ≥ 1.12 cumulative_simpson rule as METHODS.md states it: interval j
// takes the first half of the quadratic through (j, j+1, j+2) when j is even and j+2 ≤ N-1, else
// the second half of the quadratic through (j-1, j, j+1). Walking the intervals in pairs removes
// the parity test from the loop; an even N leaves one last "second half" interval. N < 3: trapezoid.
template <std::size_t kLanes, class Get, class Emit>
inline LaneArray<kLanes> simpson(std::size_t n, double h, Get&& y, Emit&& emit) {
  if (n < 3) return trapezoid<kLanes>(n, h, y, emit);
  LaneArray<kLanes> acc{};
  const double c = h / 12.0;
  std::size_t j = 0;
  for (; j + 2 <= n - 1; j += 2) {
    for (std::size_t l = 0; l < kLanes; ++l) {
      const double y0 = y(j, l);
      const double y1 = y(j + 1, l);
      const double y2 = y(j + 2, l);
      acc[l] += c * (5.0 * y0 + 8.0 * y1 - y2);
      emit(j + 1, l, acc[l]);
      acc[l] += c * (-y0 + 8.0 * y1 + 5.0 * y2);
      emit(j + 2, l, acc[l]);
    }
  }
  if (j == n - 2) {
    for (std::size_t l = 0; l < kLanes; ++l) {
      acc[l] += c * (-y(j - 1, l) + 8.0 * y(j, l) + 5.0 * y(j + 1, l));
      emit(j + 1, l, acc[l]);
    }
  }
  return acc;
}

// Adjoints, one lane. The cumulative value at node k is the sum of the increments of intervals
// j < k, so the adjoint weight of interval j is g_j = Σ_{k>j} u[k] (a suffix sum), spread back on
// the interval's stencil. add(m, value) accumulates into output m; the caller zeroes the output.
template <class Get, class Add>
inline void trapezoid_adjoint(std::size_t n, double h, Get&& u, Add&& add) {
  if (n < 2) return;  // one node: I(y) = [0], nothing flows back
  const double half = 0.5 * h;
  double g = 0.0;
  for (std::size_t j = n - 1; j-- > 0;) {
    g += u(j + 1);
    add(j, half * g);
    add(j + 1, half * g);
  }
}

template <class Get, class Add>
inline void simpson_adjoint(std::size_t n, double h, Get&& u, Add&& add) {
  if (n < 3) {
    trapezoid_adjoint(n, h, u, add);
    return;
  }
  const double c = h / 12.0;
  double g = 0.0;
  for (std::size_t j = n - 1; j-- > 0;) {
    g += u(j + 1);
    const double cg = c * g;
    const bool first_half = (j % 2 == 0) && (j + 2 <= n - 1);
    if (first_half) {
      add(j, 5.0 * cg);
      add(j + 1, 8.0 * cg);
      add(j + 2, -cg);
    } else {
      add(j - 1, -cg);
      add(j, 8.0 * cg);
      add(j + 1, 5.0 * cg);
    }
  }
}

}  // namespace gaitd::core::scan
