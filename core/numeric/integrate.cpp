#include "core/numeric/integrate.hpp"

#include <algorithm>
#include <cassert>

#include "core/numeric/scan.hpp"

namespace gaitd::core {

namespace {

// Precondition (caller bug, not external input): out has the size of the input.
void check_sizes([[maybe_unused]] std::size_t in, [[maybe_unused]] std::size_t out) {
  assert(in == out);
}

}  // namespace

void cumulative_trapezoid(std::span<const double> y, double h, std::span<double> out) {
  check_sizes(y.size(), out.size());
  const std::size_t n = std::min(y.size(), out.size());
  if (n == 0) return;
  out[0] = 0.0;
  scan::trapezoid<1>(
      n, h, [&](std::size_t k, std::size_t) { return y[k]; },
      [&](std::size_t k, std::size_t, double v) { out[k] = v; });
}

void cumulative_simpson(std::span<const double> y, double h, std::span<double> out) {
  check_sizes(y.size(), out.size());
  const std::size_t n = std::min(y.size(), out.size());
  if (n == 0) return;
  out[0] = 0.0;
  scan::simpson<1>(
      n, h, [&](std::size_t k, std::size_t) { return y[k]; },
      [&](std::size_t k, std::size_t, double v) { out[k] = v; });
}

void cumulative_trapezoid_adjoint(std::span<const double> u, double h, std::span<double> out) {
  check_sizes(u.size(), out.size());
  const std::size_t n = std::min(u.size(), out.size());
  std::fill(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(n), 0.0);
  scan::trapezoid_adjoint(
      n, h, [&](std::size_t k) { return u[k]; }, [&](std::size_t m, double v) { out[m] += v; });
}

void cumulative_simpson_adjoint(std::span<const double> u, double h, std::span<double> out) {
  check_sizes(u.size(), out.size());
  const std::size_t n = std::min(u.size(), out.size());
  std::fill(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(n), 0.0);
  scan::simpson_adjoint(
      n, h, [&](std::size_t k) { return u[k]; }, [&](std::size_t m, double v) { out[m] += v; });
}

}  // namespace gaitd::core
