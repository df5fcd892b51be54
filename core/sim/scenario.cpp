#include "core/sim/scenario.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <numbers>
#include <random>

#include "core/sim/random.hpp"

namespace gaitd::core::sim {
namespace {

constexpr double kPi = std::numbers::pi;

// Table 2 (tests/data/paper/table2_experiments.csv): distance (cm) and effective integration time
// (s), which includes the 0.05 s margins before and after the motion.
struct Experiment {
  double distance_cm;
  double effective_time_s;
};
constexpr std::array<Experiment, 8> kTable2 = {{
    {4, 4.1},
    {4, 1.7},
    {4, 0.9},
    {4, 0.5},
    {40, 4.1},
    {40, 1.7},
    {40, 0.9},
    {40, 0.625},
}};
constexpr double kPaperMargin = 0.05;

// Table 5 (tests/data/paper/table5_peaks.csv), LS and WR rows: mean acceleration (max) and
// deceleration (min) peaks, m/s². The XS rows are attenuated by its 30 Hz band limit (seed §4.2).
constexpr std::array<double, 8> kLsMax = {0.9805, 1.6469, 2.2670, 3.3490, 4.0066, 9.1446, 15.6015, 15.5820};
constexpr std::array<double, 8> kLsMin = {-0.4294, -0.9382, -1.5896, -2.7457, -2.4712, -7.9310, -13.6501, -12.8897};
constexpr std::array<double, 8> kWrMax = {0.9986, 1.6834, 2.3463, 3.2971, 4.0536, 9.1247, 15.5784, 15.5756};
constexpr std::array<double, 8> kWrMin = {-0.4785, -0.8659, -1.5780, -2.7507, -2.4107, -7.9810, -10.6316, -10.6652};

// Walk (Table 1 vCOM: 2.2–6 cm in 0.5–0.9 s): bouts of a few steps with standing in between.
constexpr double kWalkLeadRest = 2.5;
constexpr double kWalkRestMin = 2.0, kWalkRestMax = 4.0;
constexpr double kWalkHeightMin = 0.02, kWalkHeightMax = 0.06;
constexpr double kWalkStepMin = 0.5, kWalkStepMax = 0.9;
constexpr int kWalkBouts = 3;
constexpr double kStaticPeriod = 10.0;

Error bad_spec(std::string_view spec) {
  return make_error(Errc::kInvalidArgument, "unknown scenario '" + std::string(spec) +
                                                "' (expected static, paper, paper:exp1..paper:exp8 or walk)");
}

}  // namespace

Expected<PaperStroke> paper_stroke(int experiment) {
  if (experiment < 1 || experiment > 8)
    return make_error(Errc::kOutOfRange, "paper experiment " + std::to_string(experiment) + " is not in 1..8");
  const auto i = static_cast<std::size_t>(experiment - 1);
  PaperStroke s;
  s.experiment = experiment;
  s.distance = kTable2[i].distance_cm / 100.0;
  s.motion_time = kTable2[i].effective_time_s - 2.0 * kPaperMargin;
  s.peak_acc = (kLsMax[i] + kWrMax[i]) / 2.0;
  // WR's deceleration peak is truncated near −10 m/s² in Experiments 7–8 (seed §4.2, Figure 8):
  // the LS row is the better estimate of the true deceleration there.
  s.peak_dec = experiment <= 6 ? -(kLsMin[i] + kWrMin[i]) / 2.0 : -kLsMin[i];
  // D = V·(T0 − (t_a + t_d)/2) with t_a = 2V/p_a, t_d = 2V/p_d: k·V² − T0·V + D = 0,
  // k = 1/p_a + 1/p_d. The smaller root leaves a non-negative cruise; this form avoids cancellation.
  const double k = 1.0 / s.peak_acc + 1.0 / s.peak_dec;
  const double disc = s.motion_time * s.motion_time - 4.0 * k * s.distance;
  s.speed = 2.0 * s.distance / (s.motion_time + std::sqrt(disc));
  s.t_acc = 2.0 * s.speed / s.peak_acc;
  s.t_dec = 2.0 * s.speed / s.peak_dec;
  s.t_cruise = s.motion_time - s.t_acc - s.t_dec;
  return s;
}

void Scenario::add_stroke(const PaperStroke& stroke, double t0, double sign) {
  Piece p;
  p.kind = Piece::Kind::kStroke;
  p.t0 = t0;
  p.t1 = t0 + stroke.motion_time;
  p.z0 = pieces_.empty() ? 0.0 : evaluate_piece(pieces_.back(), pieces_.back().t1 - pieces_.back().t0).z;
  p.sign = sign;
  p.pa = stroke.peak_acc;
  p.ta = stroke.t_acc;
  p.v = stroke.speed;
  p.tc = stroke.t_cruise;
  p.pd = stroke.peak_dec;
  p.td = stroke.t_dec;
  pieces_.push_back(p);
  strokes_.push_back(Stroke{p.t0, p.t1, sign * stroke.distance, stroke.experiment, stroke.peak_acc, -stroke.peak_dec});
}

void Scenario::add_cycloid(double t0, double duration, double height) {
  Piece p;
  p.kind = Piece::Kind::kCycloid;
  p.t0 = t0;
  p.t1 = t0 + duration;
  p.z0 = pieces_.empty() ? 0.0 : evaluate_piece(pieces_.back(), pieces_.back().t1 - pieces_.back().t0).z;
  p.sign = height >= 0.0 ? 1.0 : -1.0;
  p.h = height;
  pieces_.push_back(p);
  const double peak = 2.0 * kPi * std::abs(height) / (duration * duration);
  strokes_.push_back(Stroke{p.t0, p.t1, height, 0, peak, -peak});
}

Expected<Scenario> Scenario::parse(std::string_view spec, std::uint64_t seed) {
  Scenario s;
  if (spec == "static") {
    s.name_ = "static";
    s.period_ = kStaticPeriod;
    return s;
  }
  if (spec == "paper") {
    s.name_ = "paper";
    double t = kPaperLeadRest;
    for (int e = 1; e <= 8; ++e) {
      const PaperStroke stroke = *paper_stroke(e);
      s.add_stroke(stroke, t, +1.0);
      t += stroke.motion_time + kPaperRest;
      s.add_stroke(stroke, t, -1.0);
      t += stroke.motion_time + kPaperRest;
    }
    s.period_ = t;
    return s;
  }
  constexpr std::string_view kExpPrefix = "paper:exp";
  if (spec.starts_with(kExpPrefix)) {
    const std::string_view digits = spec.substr(kExpPrefix.size());
    int e = 0;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), e);
    if (ec != std::errc() || end != digits.data() + digits.size() || digits.empty()) return bad_spec(spec);
    auto stroke = paper_stroke(e);
    if (!stroke)
      return make_error(Errc::kOutOfRange, "scenario '" + std::string(spec) + "': " + stroke.error().message);
    s.name_ = "paper:exp" + std::to_string(e);
    double t = kPaperLeadRest;
    s.add_stroke(*stroke, t, +1.0);
    t += stroke->motion_time + kPaperRest;
    s.add_stroke(*stroke, t, -1.0);
    t += stroke->motion_time + kPaperRest;
    s.period_ = t;
    return s;
  }
  if (spec == "walk") {
    s.name_ = "walk";
    std::mt19937_64 rng(seed);
    double t = kWalkLeadRest;
    for (int bout = 0; bout < kWalkBouts; ++bout) {
      // An even number of steps, in up/down pairs of equal height, so each bout ends at the
      // height it started from and the scenario can repeat.
      const int pairs = 2 + static_cast<int>(rng() % 3);  // 4, 6 or 8 steps
      for (int pair = 0; pair < pairs; ++pair) {
        const double height = uniform(rng, kWalkHeightMin, kWalkHeightMax);
        for (const double sign : {+1.0, -1.0}) {
          const double duration = uniform(rng, kWalkStepMin, kWalkStepMax);
          s.add_cycloid(t, duration, sign * height);
          t += duration;
        }
      }
      t += uniform(rng, kWalkRestMin, kWalkRestMax);
    }
    s.period_ = t;
    return s;
  }
  return bad_spec(spec);
}

Scenario::State Scenario::evaluate_piece(const Piece& p, double tau) {
  State st;
  if (p.kind == Piece::Kind::kCycloid) {
    // z = h·(τ/T − sin(2πτ/T)/(2π)): velocity and acceleration are zero at both ends, so steps
    // join smoothly (C²) and a bout starts and stops without a jerk in acceleration.
    const double period = p.t1 - p.t0;
    const double w = 2.0 * kPi / period;
    st.a = p.h * w / period * std::sin(w * tau);
    st.v = p.h / period * (1.0 - std::cos(w * tau));
    st.z = p.z0 + p.h * (tau / period - std::sin(w * tau) / (2.0 * kPi));
    return st;
  }
  // Stroke: a(τ) = p_a·sin²(πτ/t_a), cruise at V, then −p_d·sin²(πu/t_d); closed-form integrals
  // ∫sin²(πτ/t) = τ/2 − t·sin(2πτ/t)/(4π) and ∫∫ = τ²/4 − t²·(1 − cos(2πτ/t))/(8π²).
  double a = 0.0, v = 0.0, x = 0.0;
  if (tau < p.ta) {
    const double w = kPi / p.ta;
    const double sn = std::sin(w * tau);
    a = p.pa * sn * sn;
    v = p.pa * (tau / 2.0 - std::sin(2.0 * w * tau) / (4.0 * w));
    x = p.pa * (tau * tau / 4.0 - (1.0 - std::cos(2.0 * w * tau)) / (8.0 * w * w));
  } else if (tau < p.ta + p.tc) {
    v = p.v;
    x = p.v * p.ta / 2.0 + p.v * (tau - p.ta);
  } else {
    const double u = std::min(tau - p.ta - p.tc, p.td);
    const double w = kPi / p.td;
    const double sn = std::sin(w * u);
    a = -p.pd * sn * sn;
    v = p.v - p.pd * (u / 2.0 - std::sin(2.0 * w * u) / (4.0 * w));
    x = p.v * p.ta / 2.0 + p.v * p.tc + p.v * u - p.pd * (u * u / 4.0 - (1.0 - std::cos(2.0 * w * u)) / (8.0 * w * w));
  }
  st.a = p.sign * a;
  st.v = p.sign * v;
  st.z = p.z0 + p.sign * x;
  return st;
}

Scenario::State Scenario::evaluate(double t) const {
  State st;
  if (!(t > 0.0) || pieces_.empty()) return st;  // also catches NaN
  if (repeat_ && period_ > 0.0) t = std::fmod(t, period_);
  // The last piece starting at or before t.
  const auto it =
      std::upper_bound(pieces_.begin(), pieces_.end(), t, [](double x, const Piece& p) { return x < p.t0; });
  if (it == pieces_.begin()) return st;
  const Piece& p = *std::prev(it);
  if (t >= p.t1) {
    st.z = evaluate_piece(p, p.t1 - p.t0).z;
    return st;
  }
  return evaluate_piece(p, t - p.t0);
}

Vec3 Scenario::acceleration(double t) const {
  return Vec3(0.0, 0.0, evaluate(t).a);
}
Vec3 Scenario::velocity(double t) const {
  return Vec3(0.0, 0.0, evaluate(t).v);
}
Vec3 Scenario::position(double t) const {
  return Vec3(0.0, 0.0, evaluate(t).z);
}

}  // namespace gaitd::core::sim
