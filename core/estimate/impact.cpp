#include "core/estimate/impact.hpp"

#include <algorithm>
#include <cmath>

#include "core/estimate/detail.hpp"

namespace gaitd::core {

Vec3 restore_clipped_velocity(std::span<Vec3> acc, std::span<const std::uint8_t> clipped, double fs,
                              std::size_t rest_window, const RestContext& context) {
  const std::size_t n = acc.size();
  if (n < 3 || clipped.size() != n || !(std::isfinite(fs) && fs > 0.0)) return Vec3::Zero();
  std::size_t m = 0;
  for (std::size_t k = 1; k + 1 < n; ++k) m += clipped[k] != 0 ? 1 : 0;
  if (m == 0) return Vec3::Zero();
  const double h = 1.0 / fs;
  // DDI's drift line (METHODS.md DDI): the two rest windows' means, pooled with the context, placed
  // at the windows' mean times.
  const std::size_t rest = std::clamp<std::size_t>(rest_window, 1, n);
  Vec3 a_s = Vec3::Zero(), a_e = Vec3::Zero();
  for (std::size_t k = 0; k < rest; ++k) {
    a_s += acc[k];
    a_e += acc[n - rest + k];
  }
  const auto p = static_cast<double>(context.before), q = static_cast<double>(context.after);
  if (context.before > 0) a_s += p * context.before_mean;
  if (context.after > 0) a_e += q * context.after_mean;
  a_s /= static_cast<double>(rest) + p;
  a_e /= static_cast<double>(rest) + q;
  const detail::RestWindows windows = detail::rest_windows(n, rest, context);
  auto corrected = [&](std::size_t k) -> Vec3 { return acc[k] - (a_s + (a_e - a_s) * windows.ramp(k)); };
  // The velocity the stride ends with beyond that drift: I(a − drift)[N−1].
  Vec3 v = Vec3::Zero(), previous = corrected(0);
  for (std::size_t k = 1; k < n; ++k) {
    const Vec3 current = corrected(k);
    v += 0.5 * h * (previous + current);
    previous = current;
  }
  if (!v.allFinite()) return Vec3::Zero();
  // An interior sample's addition c enters the trapezoid sum as h·c: m shares of −v/(m·h) cancel it.
  const Vec3 share = -v / (static_cast<double>(m) * h);
  for (std::size_t k = 1; k + 1 < n; ++k)
    if (clipped[k] != 0) acc[k] += share;
  return -v;
}

}  // namespace gaitd::core
