#pragma once
// A device time mapped to the host clock (core/timing/clock_map.hpp). Plain data: it travels in
// results through lock-free rings.
#include <cstdint>

namespace gaitd::core {

struct HostTime {
  std::int64_t ns = 0;       // host CLOCK_MONOTONIC, ns (the clock of RawSample::host_ns)
  double uncertainty = 0.0;  // s, how far the mapping may be off (ClockMap::map)
  bool valid = false;        // false: no mapping yet (no sample with a host time seen)
  bool operator==(const HostTime&) const = default;
};

}  // namespace gaitd::core
