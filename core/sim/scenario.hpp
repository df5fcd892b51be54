#pragma once
// Motion scenarios of the simulator (DESIGN.md §4): the true kinematics, in the global frame
// (x = magnetic north, y = west, z = up), gravity excluded.
//   static      – no motion
//   paper       – Table 2 experiments 1–8 in turn, each stroke up then back down, rest between
//   paper:expN  – experiment N only (N = 1..8), strokes alternating up/down with rest between
//   walk        – bouts of vertical centre-of-mass motion, 2–6 cm per step at 0.5–0.9 s per step,
//                 separated by standing
// Every scenario starts with ≥ 2 s of rest (a 1 s calibration window fits) and ends at rest at
// its starting position. Kinematics are analytic (closed forms, no numerical integration); the
// construction is documented in docs/SIMULATOR.md.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/expected.hpp"
#include "core/types.hpp"

namespace gaitd::core::sim {

// Ground truth of one motion (one robot stroke, one step), margins excluded.
struct Stroke {
  double t_start = 0.0;   // s, motion onset
  double t_end = 0.0;     // s, motion end (velocity back to zero)
  double distance = 0.0;  // m, signed, along z (up positive)
  int experiment = 0;     // Table 2 id (1..8), 0 for other scenarios
  double peak_acc = 0.0;  // m/s², true acceleration peak in the motion direction (> 0)
  double peak_dec = 0.0;  // m/s², true deceleration peak in the motion direction (< 0)
};

// Rest durations of the paper scenarios (s): before the first stroke, and after every stroke.
inline constexpr double kPaperLeadRest = 2.5;
inline constexpr double kPaperRest = 2.0;

// The stroke construction for one Table 2 experiment (1..8): Hann pulses of peak p_a and p_d,
// lengths t_a = 2V/p_a and t_d = 2V/p_d, cruise V for t_c (docs/SIMULATOR.md).
struct PaperStroke {
  int experiment = 0;
  double distance = 0.0;     // m (Table 2)
  double motion_time = 0.0;  // s, T0 = Table 2 effective time − 2·0.05 s margins
  double peak_acc = 0.0;     // p_a, m/s²
  double peak_dec = 0.0;     // p_d, m/s² (magnitude)
  double speed = 0.0;        // V, m/s
  double t_acc = 0.0;        // t_a, s
  double t_cruise = 0.0;     // t_c, s
  double t_dec = 0.0;        // t_d, s
};
// kOutOfRange for an experiment outside 1..8.
Expected<PaperStroke> paper_stroke(int experiment);

class Scenario {
 public:
  // Parses "static", "paper", "paper:expN", "walk". Seeded: walk step lengths/times and rest
  // durations vary with the seed; the paper strokes and rests do not.
  static Expected<Scenario> parse(std::string_view spec, std::uint64_t seed = 1);

  // Loop forever: time wraps at period(). Without it the scenario rests after period().
  Scenario& repeat(bool on = true) {
    repeat_ = on;
    return *this;
  }
  bool repeats() const { return repeat_; }

  // True kinematics at time t (global frame). Before t = 0 the scenario is at rest at the origin.
  Vec3 acceleration(double t) const;
  Vec3 velocity(double t) const;
  Vec3 position(double t) const;

  // Strokes of one period, in time order.
  const std::vector<Stroke>& strokes() const { return strokes_; }
  double period() const { return period_; }
  const std::string& name() const { return name_; }

 private:
  // One motion primitive along z between t0 and t1 (defined in scenario.cpp).
  struct Piece {
    enum class Kind : std::uint8_t { kStroke, kCycloid };
    Kind kind = Kind::kStroke;
    double t0 = 0.0;
    double t1 = 0.0;
    double z0 = 0.0;    // position at t0
    double sign = 1.0;  // motion direction (±1)
    // kStroke: pulse peaks, lengths and cruise speed (PaperStroke); kCycloid: height h (m), T = t1 − t0.
    double pa = 0.0, ta = 0.0, v = 0.0, tc = 0.0, pd = 0.0, td = 0.0, h = 0.0;
  };
  struct State {
    double a = 0.0, v = 0.0, z = 0.0;
  };
  State evaluate(double t) const;
  static State evaluate_piece(const Piece& piece, double tau);
  void add_stroke(const PaperStroke& stroke, double t0, double sign);
  void add_cycloid(double t0, double duration, double height);

  std::string name_;
  double period_ = 0.0;
  bool repeat_ = false;
  std::vector<Stroke> strokes_;
  std::vector<Piece> pieces_;
};

}  // namespace gaitd::core::sim
