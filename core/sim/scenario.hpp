#pragma once
// Motion scenarios of the simulator (DESIGN.md §4): the true kinematics, in the global frame
// (x = magnetic north, y = west, z = up), gravity excluded.
//   static      – no motion
//   paper       – Table 2 experiments 1–8 in turn, each stroke up then back down, rest between
//   paper:expN  – experiment N only (N = 1..8), strokes alternating up/down with rest between
//   walk        – cyclic vertical centre-of-mass motion, 2–6 cm per step at 0.5–0.9 s per step
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/expected.hpp"
#include "core/types.hpp"

namespace gaitd::core::sim {

// Ground truth of one motion (one robot stroke, one step), margins excluded.
struct Stroke {
  double t_start = 0.0;    // s, motion onset
  double t_end = 0.0;      // s, motion end (velocity back to zero)
  double distance = 0.0;   // m, signed, along z (up positive)
  int experiment = 0;      // Table 2 id (1..8), 0 for other scenarios
  double peak_acc = 0.0;   // m/s², true acceleration peak (motion direction)
  double peak_dec = 0.0;   // m/s², true deceleration peak (negative)
};

class Scenario {
 public:
  // Parses "static", "paper", "paper:expN", "walk". Seeded: walk step lengths/times and rest
  // durations vary with the seed; the paper strokes do not.
  static Expected<Scenario> parse(std::string_view spec, std::uint64_t seed = 1);

  // True kinematics at time t ≥ 0 (global frame). With repeat(), time wraps at period().
  Vec3 acceleration(double t) const;
  Vec3 velocity(double t) const;
  Vec3 position(double t) const;

  // Strokes of one period, in time order.
  const std::vector<Stroke>& strokes() const { return strokes_; }
  double period() const { return period_; }
  const std::string& name() const { return name_; }

 private:
  struct Piece;  // one motion primitive (implementation detail, defined in scenario.cpp)
  std::string name_;
  double period_ = 0.0;
  std::vector<Stroke> strokes_;
  std::vector<double> piece_data_;  // the implementation's parameters (kept opaque)
};

}  // namespace gaitd::core::sim
