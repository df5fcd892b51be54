#include "core/sensor.hpp"

#include <cmath>
#include <numbers>

namespace gaitd::core {

double SensorInfo::datasheet_sigma() const {
  return noise_density * std::sqrt(std::numbers::pi * bandwidth_hz / 2.0);
}

double SensorInfo::datasheet_phi() const {
  if (rate_hz <= 0.0) return 0.0;
  return std::exp(-2.0 * std::numbers::pi * bandwidth_hz / rate_hz);
}

}  // namespace gaitd::core
