#pragma once
// What daemon_bench and fanout_floor share: the clock both sides of a latency are stamped with, and
// the percentiles they report.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <time.h>
#include <vector>

namespace gaitd::bench {

// CLOCK_MONOTONIC, what std::chrono::steady_clock (core::SteadyClock) reads, so that stamps taken
// in another process (gaitd) compare.
inline std::int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// Linear interpolation between closest ranks; NaN for no values.
inline double percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double rank = p / 100.0 * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(rank));
  const auto hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (rank - static_cast<double>(lo));
}

}  // namespace gaitd::bench
