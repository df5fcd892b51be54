#include "core/sim/scenario.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <numbers>
#include <random>

#include "core/sim/paper_tables.hpp"
#include "core/sim/random.hpp"
#include "core/sim/spec_options.hpp"

namespace gaitd::core::sim {
namespace {

constexpr double kPi = std::numbers::pi;

// Table 2's effective integration time includes 0.05 s margins before and after the motion.
constexpr double kPaperMargin = 0.05;

// vcom (Table 1 vCOM: 2.2–6 cm in 0.5–0.9 s): bouts of a few steps with standing in between.
constexpr double kVcomLeadRest = 2.5;
constexpr double kVcomRestMin = 2.0, kVcomRestMax = 4.0;
constexpr double kVcomHeightMin = 0.02, kVcomHeightMax = 0.06;
constexpr double kVcomStepMin = 0.5, kVcomStepMax = 0.9;
constexpr int kVcomBouts = 3;
constexpr double kStaticPeriod = 10.0;

// Magnetic disturbance (`steel=X`): X times steel_field() (gauss, global frame) over the middle of
// the period, faded in and out over kSteelRamp. With X = 1 the earth field (0.2, 0, −0.44) G becomes
// (0.35, 0.1, −0.19) G: |B| 0.48 → 0.41 G and the dip 66° → 28°, what a steel table leg or a
// treadmill frame a few centimetres away does.
Vec3 steel_field() {
  return Vec3(0.15, 0.10, 0.25);
}
constexpr double kSteelFrom = 0.4, kSteelTo = 0.7;  // fractions of the period
constexpr double kSteelRamp = 1.0;                  // s
constexpr double kMaxSteel = 10.0;

// The 3-D families report their own option errors; this is for a name nobody knows.
Error bad_spec(std::string_view spec) {
  return make_error(Errc::kInvalidArgument,
                    "unknown scenario '" + std::string(spec) + "' (expected " + std::string(kScenarioNames) + ")");
}

// Legacy families take only `steel=X` after the name (paper also its expN first).
Expected<double> legacy_options(std::string_view spec, const std::vector<std::string_view>& options) {
  const OptionParser parser(spec, "steel=X; scenarios: " + std::string(kScenarioNames));
  double steel = 0.0;
  for (const std::string_view token : options) {
    std::string_view key, value;
    if (!OptionParser::split(token, key, value) || key != "steel") return parser.unknown(token);
    if (auto ok = parser.number(value, key, 0.0, kMaxSteel, steel); !ok) return ok.error();
  }
  return steel;
}

double wrap_angle(double x) {
  const double r = std::remainder(x, 2.0 * kPi);
  return r <= -kPi ? kPi : r;
}

// max over [0, T] of z(τ) − z(0): a dense scan, then golden-section search around the best sample
// (z is smooth, so it is unimodal there).
double max_rise(const MotionPiece& p) {
  const double duration = p.t1 - p.t0;
  const auto z = [&](double tau) { return p.position[2].at(tau).value; };
  const double z0 = z(0.0);
  const int n = std::max(400, static_cast<int>(duration * 4000.0));
  int best = 0;
  double best_z = z0;
  for (int k = 1; k <= n; ++k) {
    const double zk = z(duration * k / n);
    if (zk > best_z) best_z = zk, best = k;
  }
  double lo = duration * std::max(0, best - 1) / n, hi = duration * std::min(n, best + 1) / n;
  const double ratio = (std::sqrt(5.0) - 1.0) / 2.0;
  for (int it = 0; it < 60; ++it) {
    const double a = hi - ratio * (hi - lo), b = lo + ratio * (hi - lo);
    if (z(a) < z(b)) {
      lo = a;
    } else {
      hi = b;
    }
  }
  return std::max({0.0, best_z - z0, z((lo + hi) / 2.0) - z0});
}

}  // namespace

Expected<PaperStroke> paper_stroke(int experiment) {
  if (experiment < 1 || experiment > 8)
    return make_error(Errc::kOutOfRange, "paper experiment " + std::to_string(experiment) + " is not in 1..8");
  // The paper's tables (core/sim/paper_tables.hpp, from tests/data/paper): Table 2's distance and
  // effective time, Table 5's LS and WR peaks (the XS rows are attenuated by its 30 Hz band limit,
  // seed §4.2). The shape check of load_paper_tables() guarantees every row looked up here.
  const Expected<PaperTables>& tables = paper_tables();
  if (!tables) return make_error(tables.error().code, "the paper's tables: " + tables.error().message);
  const PaperTables::Experiment& row = *tables->find_experiment(experiment);
  const PaperTables::Peaks& ls = *tables->find_peaks("ls");
  const PaperTables::Peaks& wr = *tables->find_peaks("wr");
  const auto i = static_cast<std::size_t>(experiment - 1);
  PaperStroke s;
  s.experiment = experiment;
  s.distance = row.distance_m;
  s.motion_time = row.effective_s - 2.0 * kPaperMargin;
  s.peak_acc = (ls.max[i] + wr.max[i]) / 2.0;
  // WR's deceleration peak is truncated near −10 m/s² in Experiments 7–8 (seed §4.2, Figure 8):
  // the LS row is the better estimate of the true deceleration there.
  s.peak_dec = experiment <= 6 ? -(ls.min[i] + wr.min[i]) / 2.0 : -ls.min[i];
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
  std::vector<std::string_view> tokens = split_options(spec);
  const std::string_view family = tokens.front();
  tokens.erase(tokens.begin());
  if (family == "strokes") return parse_strokes(spec, tokens);
  if (family == "walk") return parse_walk(spec, tokens, seed);
  Scenario s;
  s.name_ = std::string(spec);
  if (family == "static") {
    s.period_ = kStaticPeriod;
  } else if (family == "paper") {
    int experiment = 0;  // 0 = all of them
    constexpr std::string_view kExp = "exp";
    if (!tokens.empty() && tokens.front().starts_with(kExp) && tokens.front().find('=') == std::string_view::npos) {
      const std::string_view digits = tokens.front().substr(kExp.size());
      const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), experiment);
      if (ec != std::errc() || end != digits.data() + digits.size() || digits.empty()) return bad_spec(spec);
      auto stroke = paper_stroke(experiment);
      if (!stroke)
        return make_error(Errc::kOutOfRange, "scenario '" + std::string(spec) + "': " + stroke.error().message);
      tokens.erase(tokens.begin());
    }
    double t = kPaperLeadRest;
    for (int e = experiment == 0 ? 1 : experiment; e <= (experiment == 0 ? 8 : experiment); ++e) {
      auto made = paper_stroke(e);
      if (!made) return made.error();
      const PaperStroke stroke = *made;
      s.add_stroke(stroke, t, +1.0);
      t += stroke.motion_time + kPaperRest;
      s.add_stroke(stroke, t, -1.0);
      t += stroke.motion_time + kPaperRest;
    }
    s.period_ = t;
  } else if (family == "vcom") {
    std::mt19937_64 rng(seed);
    double t = kVcomLeadRest;
    for (int bout = 0; bout < kVcomBouts; ++bout) {
      // An even number of steps, in up/down pairs of equal height, so each bout ends at the
      // height it started from and the scenario can repeat.
      const int pairs = 2 + static_cast<int>(rng() % 3);  // 4, 6 or 8 steps
      for (int pair = 0; pair < pairs; ++pair) {
        const double height = uniform(rng, kVcomHeightMin, kVcomHeightMax);
        for (const double sign : {+1.0, -1.0}) {
          const double duration = uniform(rng, kVcomStepMin, kVcomStepMax);
          s.add_cycloid(t, duration, sign * height);
          t += duration;
        }
      }
      t += uniform(rng, kVcomRestMin, kVcomRestMax);
    }
    s.period_ = t;
  } else {
    return bad_spec(spec);
  }
  auto steel = legacy_options(spec, tokens);
  if (!steel) return steel.error();
  s.finish_legacy_strokes();
  s.set_steel(*steel);
  return s;
}

void Scenario::finish_legacy_strokes() {
  for (std::size_t i = 0; i < strokes_.size(); ++i) {
    Stroke& st = strokes_[i];
    st.displacement = Vec3(0.0, 0.0, st.distance);
    // Every legacy motion is monotonic along z: an up stroke or step rises by its distance.
    st.clearance = std::max(0.0, st.distance);
    st.rest_before = st.t_start - (i == 0 ? 0.0 : strokes_[i - 1].t_end);
    st.rest_after = (i + 1 < strokes_.size() ? strokes_[i + 1].t_start : period_) - st.t_end;
  }
}

void Scenario::set_steel(double strength) {
  steel_ = strength;
  steel_t0_ = kSteelFrom * period_;
  steel_t1_ = kSteelTo * period_;
}

Vec3 Scenario::magnetic_disturbance(double t) const {
  if (steel_ == 0.0 || !(t >= 0.0)) return Vec3::Zero();
  double ti = t + start_;
  if (repeat_ && period_ > 0.0) ti = std::fmod(ti, period_);
  if (ti <= steel_t0_ || ti >= steel_t1_) return Vec3::Zero();
  // Smooth in and out: the sensor approaches the steel and leaves it again.
  const double ramp = std::min(kSteelRamp, (steel_t1_ - steel_t0_) / 4.0);
  const double in = profile_jet(Profile::kSmooth, (ti - steel_t0_) / ramp).value;
  const double out = profile_jet(Profile::kSmooth, (steel_t1_ - ti) / ramp).value;
  return steel_ * std::min(in, out) * steel_field();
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

Kinematics Scenario::kinematics(double t) const {
  if (motions_.empty()) {
    const State st = evaluate(t);
    Kinematics k;
    k.position = Vec3(0.0, 0.0, st.z);
    k.velocity = Vec3(0.0, 0.0, st.v);
    k.acceleration = Vec3(0.0, 0.0, st.a);
    return k;
  }
  if (!(t >= 0.0)) {  // before the recording (and NaN): at rest in the state at t = 0
    Kinematics k = kinematics(0.0);
    k.velocity = k.acceleration = k.angular_rate = Vec3::Zero();
    return k;
  }
  const double ti = t + start_;
  if (!repeat_ || !(period_ > 0.0) || ti < period_) return motion_state(ti);
  // Period k continues from where period k − 1 ended: turned by k·Δψ about +z and displaced by
  // the sum of the earlier periods' (turned) displacements (docs/SIMULATOR.md "Repetition").
  const double periods = std::floor(ti / period_);
  Kinematics k = motion_state(ti - periods * period_);
  const double turn = periods * period_yaw_;
  const Eigen::Quaterniond g(Eigen::AngleAxisd(turn, Vec3::UnitZ()));
  const double half = period_yaw_ / 2.0;
  // Σ_{j<n} Rz(j·Δψ)·d in closed form (a geometric series of rotations).
  Vec3 shift = periods * period_shift_;
  if (std::abs(std::sin(half)) > 1e-12) {
    const double gain = std::sin(periods * half) / std::sin(half);
    const double phase = (periods - 1.0) * half;
    const double c = std::cos(phase) * gain, s = std::sin(phase) * gain;
    shift.x() = c * period_shift_.x() - s * period_shift_.y();
    shift.y() = s * period_shift_.x() + c * period_shift_.y();
  }
  k.position = g * (k.position - initial_.position) + initial_.position + shift;
  k.velocity = g * k.velocity;
  k.acceleration = g * k.acceleration;
  k.attitude = g * k.attitude;
  return k;
}

Kinematics Scenario::motion_state(double t) const {
  const auto it =
      std::upper_bound(motions_.begin(), motions_.end(), t, [](double x, const MotionPiece& p) { return x < p.t0; });
  if (it == motions_.begin()) return initial_;
  const MotionPiece& p = *std::prev(it);
  if (t < p.t1) return p.at(t - p.t0);
  Kinematics k = p.at(p.t1 - p.t0);  // at rest where the piece ended: exactly still
  k.velocity = k.acceleration = k.angular_rate = Vec3::Zero();
  return k;
}

Vec3 Scenario::acceleration(double t) const {
  if (!motions_.empty()) return kinematics(t).acceleration;
  return Vec3(0.0, 0.0, evaluate(t).a);
}
Vec3 Scenario::velocity(double t) const {
  if (!motions_.empty()) return kinematics(t).velocity;
  return Vec3(0.0, 0.0, evaluate(t).v);
}
Vec3 Scenario::position(double t) const {
  if (!motions_.empty()) return kinematics(t).position;
  return Vec3(0.0, 0.0, evaluate(t).z);
}

MotionPiece& Scenario::add_motion(double t0, double t1) {
  const Kinematics from = end_state();
  MotionPiece& p = motions_.emplace_back();
  p.t0 = t0;
  p.t1 = t1;
  for (int i = 0; i < 3; ++i) p.position[static_cast<std::size_t>(i)].base = from.position[i];
  const Vec3 angles = motions_.size() == 1 ? initial_angles_ : end_angles(motions_[motions_.size() - 2]);
  p.yaw.base = angles[0];
  p.pitch.base = angles[1];
  p.roll.base = angles[2];
  return p;
}

Kinematics Scenario::end_state() const {
  if (motions_.empty()) return initial_;
  const MotionPiece& p = motions_.back();
  Kinematics k = p.at(p.t1 - p.t0);
  k.velocity = k.acceleration = k.angular_rate = Vec3::Zero();
  return k;
}

Vec3 Scenario::end_angles(const MotionPiece& p) {
  const double tau = p.t1 - p.t0;
  return Vec3(p.yaw.at(tau).value, p.pitch.at(tau).value, p.roll.at(tau).value);
}

void Scenario::finish_motions(double period, double start, std::vector<Stroke> seeds) {
  period_ = period;
  start_ = start;
  initial_.attitude = euler_zyx(initial_angles_[0], initial_angles_[1], initial_angles_[2]);
  rotates_ = initial_angles_ != Vec3::Zero();
  for (const MotionPiece& p : motions_) rotates_ = rotates_ || p.rotates();
  if (!motions_.empty()) {
    period_yaw_ = end_angles(motions_.back())[0] - initial_angles_[0];
    period_shift_ = end_state().position - initial_.position;
  }
  strokes_.clear();
  for (std::size_t i = 0; i < motions_.size(); ++i) {
    const MotionPiece& p = motions_[i];
    if (p.t0 < start) continue;  // begun before the recording started
    Stroke st = seeds[i];
    const double duration = p.t1 - p.t0;
    st.t_start = p.t0 - start;
    st.t_end = p.t1 - start;
    st.displacement = p.at(duration).position - p.at(0.0).position;
    st.heading_change = wrap_angle(p.yaw.at(duration).value - p.yaw.at(0.0).value);
    st.clearance = max_rise(p);
    const double previous_end = i == 0 ? 0.0 : motions_[i - 1].t1;
    st.rest_before = p.t0 - std::max(previous_end, start);
    st.rest_after = (i + 1 < motions_.size() ? motions_[i + 1].t0 : period) - p.t1;
    strokes_.push_back(st);
  }
}

}  // namespace gaitd::core::sim
