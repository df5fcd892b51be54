#pragma once
// Basic numeric types shared by every layer. Units are SI throughout (m, s, m/s², rad/s).
#include <Eigen/Core>
#include <cstdint>

namespace gaitd::core {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// Index of a stream inside one daemon / one analysis run. Assigned in order of appearance.
using StreamId = std::uint16_t;

inline constexpr double kStandardGravity = 9.80665;  // m/s²

}  // namespace gaitd::core
