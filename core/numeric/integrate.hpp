#pragma once
// Cumulative integration rules of METHODS.md ("Notation"). out may alias nothing; out.size() == y.size().
#include <span>

namespace gaitd::core {

// I(y)[0] = 0, I(y)[k] = I(y)[k-1] + h·(y[k-1] + y[k])/2.
void cumulative_trapezoid(std::span<const double> y, double h, std::span<double> out);
// SciPy ≥ 1.12 cumulative_simpson rule (METHODS.md); N < 3 falls back to trapezoid.
void cumulative_simpson(std::span<const double> y, double h, std::span<double> out);
// Adjoints (transposes) of the two linear maps: out = Iᵀ·u, out = Sᵀ·u. Used by the noise model.
void cumulative_trapezoid_adjoint(std::span<const double> u, double h, std::span<double> out);
void cumulative_simpson_adjoint(std::span<const double> u, double h, std::span<double> out);

}  // namespace gaitd::core
