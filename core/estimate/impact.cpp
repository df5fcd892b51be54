#include "core/estimate/impact.hpp"

#include <algorithm>
#include <cmath>

#include "core/estimate/detail.hpp"
#include "core/numeric/scan.hpp"

namespace gaitd::core {

Vec3 restore_clipped_velocity(std::span<Vec3> acc, std::span<const std::uint8_t> clipped, double fs,
                              std::size_t rest_window, const RestContext& context) {
  const std::size_t n = acc.size();
  if (n < 3 || clipped.size() != n || !(std::isfinite(fs) && fs > 0.0)) return Vec3::Zero();
  std::size_t m = 0;
  for (std::size_t k = 1; k + 1 < n; ++k) m += clipped[k] != 0 ? 1 : 0;
  if (m == 0) return Vec3::Zero();
  const double h = 1.0 / fs;
  // DDI's drift line (METHODS.md DDI) and the velocity the stride ends with beyond it: I(a − drift)[N−1].
  const std::size_t rest = std::clamp<std::size_t>(rest_window, 1, n);
  const detail::RestLevels levels = detail::rest_levels(acc, rest, context);
  const detail::RestWindows windows = detail::rest_windows(n, rest, context);
  const auto end = scan::trapezoid<3>(
      n, h,
      [&](std::size_t k, std::size_t l) {
        const double drift = levels.start[l] + (levels.end[l] - levels.start[l]) * windows.ramp(k);
        return acc[k].coeff(static_cast<Eigen::Index>(l)) - drift;
      },
      [](std::size_t, std::size_t, double) {});
  const Vec3 v(end[0], end[1], end[2]);
  if (!v.allFinite()) return Vec3::Zero();
  // An interior sample's addition c enters the trapezoid sum as h·c: m shares of −v/(m·h) cancel it.
  const Vec3 share = -v / (static_cast<double>(m) * h);
  for (std::size_t k = 1; k + 1 < n; ++k)
    if (clipped[k] != 0) acc[k] += share;
  return -v;
}

}  // namespace gaitd::core
