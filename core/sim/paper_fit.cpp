#include "core/sim/paper_fit.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/estimate/noise.hpp"

namespace gaitd::core::sim {
namespace {

// The committed fit: `gaitctl reproduce --fit-profiles` (layout: 1 s calibration, 60 s recording —
// one of the reproduction's 10; targets: Table A1 CMS and MSI for t ≤ 2 s). docs/VALIDATION.md lists
// the fit's residuals.
constexpr std::array<PaperFitParameters, 3> kFitted = {{
    // XS and WR: the fit drives σb to ≈ 0 — their Table A1 columns are white noise (k·σc) plus the
    // calibration's residual bias; LS shows a bias instability of ≈ 1 mm/s² with τ ≈ 3 s.
    {"xs", 1.1037, 8.9574e-09, 0.6734},
    {"ls", 1.7555, 9.6263e-04, 2.69},
    {"wr", 1.3066, 9.1731e-06, 0.024682},
}};

// Σᵢⱼ c_i c_j φ^|i−j| (the unit-variance AR(1) quadratic form).
double quad(std::span<const double> c, double phi) {
  const double s = predicted_noise(c, 1.0, phi);
  return s * s;
}

std::size_t samples_of(double seconds, double fs) {
  return static_cast<std::size_t>(std::max(0.0, std::round(seconds * fs)));
}

std::size_t calib_samples(const StaticLayout& layout, double fs) {
  // StreamPipeline: the calibration window holds max(8, round(calib_window_s·fs)) samples.
  return std::max<std::size_t>(8, samples_of(layout.calib_window_s, fs));
}

// A fixed window of τ spans n = round(τ·fs) sample intervals: n + 1 samples, and the next window
// starts at the sample after its last (core/segment/segmenter.cpp, push_fixed). With n samples
// instead, the model was 13 % low against the reproduction at 0.1 s for XS (12 vs 13 samples).
std::size_t window_samples(std::size_t intervals) {
  return intervals + 1;
}

// Precomputed per (method, window): the weights and their O(N) summaries.
struct WindowTerms {
  std::size_t n = 0;  // samples in the window, which is also the stride between windows
  double sum = 0.0;   // Σc: sensitivity to a constant offset
  std::vector<double> c;
};

Expected<WindowTerms> window_terms(Method method, std::size_t intervals, double fs) {
  WindowTerms w;
  w.n = window_samples(intervals);
  w.c.resize(w.n);
  EstimatorParams params;
  params.fs = fs;
  // Fixed segmentation: DDI averages 10 % of the segment's duration at each end (METHODS.md, DDI).
  params.rest_window =
      std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(0.1 * static_cast<double>(intervals))));
  if (auto ok = method_weights(method, w.n, params, false, w.c); !ok) return ok.error();
  for (double x : w.c) w.sum += x;
  return w;
}

// E[D²] averaged over the M windows of one recording (see paper_fit.hpp for the error model).
double mean_square(const SensorProfile& p, const WindowTerms& w, std::size_t n_cal, std::size_t first,
                   std::size_t windows) {
  const double fs = p.info.rate_hz;
  const double sigma_w = p.info.datasheet_sigma();
  const double phi_w = p.info.datasheet_phi();
  const double var_q = p.info.resolution > 0.0 ? p.info.resolution * p.info.resolution / 12.0 : 0.0;
  const std::vector<double> u(n_cal, 1.0 / static_cast<double>(n_cal));

  // Window noise, and the calibration window's mean noise frozen into |g| (independent of the
  // window: the AR(1) correlation has died out after ≥ 1 sample of 30 Hz bandwidth … and the
  // windows used are later than the calibration window).
  double c2 = 0.0;
  for (double x : w.c) c2 += x * x;
  double ms = sigma_w * sigma_w * quad(w.c, phi_w) + var_q * c2;
  ms += (sigma_w * sigma_w * quad(u, phi_w) + var_q / static_cast<double>(n_cal)) * w.sum * w.sum;

  if (p.bias_instability > 0.0 && p.bias_tau_s > 0.0) {
    const double sb2 = p.bias_instability * p.bias_instability;
    const double phi_b = std::exp(-1.0 / (fs * p.bias_tau_s));
    // Cov(g[s+k], ḡ_cal) = σb²·φ^(s+k−(n_cal−1))·κ, κ = mean of φ^m over the calibration window.
    double kappa = 0.0, pm = 1.0;
    for (std::size_t m = 0; m < n_cal; ++m, pm *= phi_b) kappa += pm;
    kappa /= static_cast<double>(n_cal);
    double ck = 0.0, pk = 1.0;  // Σ c_k φ^k
    for (double x : w.c) {
      ck += x * pk;
      pk *= phi_b;
    }
    // Mean over windows j of φ^(first + j·N − (n_cal − 1)): a geometric series.
    const double step = std::pow(phi_b, static_cast<double>(w.n));
    const double lead = std::pow(phi_b, static_cast<double>(first) - static_cast<double>(n_cal - 1));
    double geo = 0.0;
    if (windows > 0) {
      geo = (std::abs(1.0 - step) < 1e-15) ? static_cast<double>(windows)
                                           : (1.0 - std::pow(step, static_cast<double>(windows))) / (1.0 - step);
      geo *= lead / static_cast<double>(windows);
    }
    ms += sb2 * (quad(w.c, phi_b) - 2.0 * w.sum * kappa * ck * geo + w.sum * w.sum * quad(u, phi_b));
  }
  return ms;
}

bool usable(const SensorProfile& p) {
  return std::isfinite(p.info.rate_hz) && p.info.rate_hz > 0.0 && std::isfinite(p.info.noise_density) &&
         p.info.noise_density >= 0.0 && std::isfinite(p.info.bandwidth_hz) && p.info.bandwidth_hz > 0.0 &&
         std::isfinite(p.bias_instability) && std::isfinite(p.bias_tau_s);
}

}  // namespace

Expected<PaperFitParameters> paper_fit_parameters(std::string_view sensor) {
  for (const auto& p : kFitted)
    if (p.sensor == sensor) return p;
  return make_error(Errc::kInvalidArgument,
                    "no paper-fit parameters for sensor '" + std::string(sensor) + "' (expected xs, ls or wr)");
}

Expected<SensorProfile> apply_paper_fit(const PaperFitParameters& parameters) {
  if (!(parameters.noise_scale > 0.0) || !(parameters.bias_instability >= 0.0) || !(parameters.bias_tau_s > 0.0) ||
      !std::isfinite(parameters.noise_scale) || !std::isfinite(parameters.bias_instability) ||
      !std::isfinite(parameters.bias_tau_s))
    return make_error(Errc::kInvalidArgument, "paper-fit parameters must be finite and positive");
  auto profile = sensor_profile(std::string(parameters.sensor) + ":noise");
  if (!profile) return profile.error();
  profile->info.noise_density *= parameters.noise_scale;
  profile->bias_instability = parameters.bias_instability;
  profile->bias_tau_s = parameters.bias_tau_s;
  return profile;
}

Expected<SensorProfile> paper_fit_profile(std::string_view sensor) {
  auto parameters = paper_fit_parameters(sensor);
  if (!parameters) return parameters.error();
  return apply_paper_fit(*parameters);
}

std::size_t static_window_count(const StaticLayout& layout, double window_s, double fs) {
  const std::size_t n = samples_of(window_s, fs);
  const std::size_t total = samples_of(layout.duration_s, fs);
  const std::size_t first = calib_samples(layout, fs) - 1;
  if (n < 2 || total <= first) return 0;
  return (total - first) / window_samples(n);
}

Expected<double> static_error_model(const SensorProfile& profile, Method method, double window_s,
                                    const StaticLayout& layout) {
  if (!usable(profile)) return make_error(Errc::kInvalidArgument, "static_error_model: unusable profile");
  if (method == Method::kOfi)
    return make_error(Errc::kInvalidArgument, "static_error_model: OFI depends on its searched cut-off");
  const double fs = profile.info.rate_hz;
  const std::size_t n = samples_of(window_s, fs);
  if (n < 3) return make_error(Errc::kInvalidArgument, "static_error_model: window shorter than 3 samples");
  auto terms = window_terms(method, n, fs);
  if (!terms) return terms.error();
  const std::size_t n_cal = calib_samples(layout, fs);
  const std::size_t windows = static_window_count(layout, window_s, fs);
  if (windows == 0) return make_error(Errc::kInvalidArgument, "static_error_model: recording shorter than a window");
  return std::sqrt(std::max(0.0, mean_square(profile, *terms, n_cal, n_cal - 1, windows)));
}

Expected<FitReport> fit_paper_profile(std::string_view sensor, const std::vector<StaticTarget>& targets,
                                      const StaticLayout& layout) {
  if (targets.empty()) return make_error(Errc::kInvalidArgument, "fit_paper_profile: no targets");
  auto base = sensor_profile(std::string(sensor) + ":noise");
  if (!base) return base.error();
  const double fs = base->info.rate_hz;
  const std::size_t n_cal = calib_samples(layout, fs);

  struct Prepared {
    WindowTerms cms, msi;
    std::size_t windows = 0;
    StaticTarget target;
  };
  std::vector<Prepared> prepared;
  for (const auto& t : targets) {
    if (!(t.cms > 0.0) || !(t.msi > 0.0)) return make_error(Errc::kInvalidArgument, "fit_paper_profile: bad target");
    const std::size_t n = samples_of(t.window_s, fs);
    auto cms = window_terms(Method::kCms, n, fs);
    if (!cms) return cms.error();
    auto msi = window_terms(Method::kMsi, n, fs);
    if (!msi) return msi.error();
    const std::size_t windows = static_window_count(layout, t.window_s, fs);
    if (windows == 0) return make_error(Errc::kInvalidArgument, "fit_paper_profile: recording shorter than a window");
    prepared.push_back({std::move(*cms), std::move(*msi), windows, t});
  }

  FitReport report;
  auto model_of = [&](const SensorProfile& p, const Prepared& q) {
    return std::array<double, 2>{std::sqrt(mean_square(p, q.cms, n_cal, n_cal - 1, q.windows)),
                                 std::sqrt(mean_square(p, q.msi, n_cal, n_cal - 1, q.windows))};
  };
  // x = (ln k, ln σb, ln τb)
  auto profile_of = [&](const std::array<double, 3>& x) {
    SensorProfile p = *base;
    p.info.noise_density = base->info.noise_density * std::exp(x[0]);
    p.bias_instability = std::exp(x[1]);
    p.bias_tau_s = std::exp(x[2]);
    return p;
  };
  auto cost = [&](const std::array<double, 3>& x) {
    ++report.evaluations;
    // k < 1 would claim a sensor better than its datasheet; τb is kept within what the recording
    // can show (0.01 s … 1000 s).
    if (x[0] < 0.0 || x[0] > std::log(5.0) || x[2] < std::log(0.01) || x[2] > std::log(1000.0) || x[1] > std::log(0.5))
      return std::numeric_limits<double>::infinity();
    const SensorProfile p = profile_of(x);
    double e = 0.0;
    for (const auto& q : prepared) {
      const auto m = model_of(p, q);
      for (double r : {m[0] / q.target.cms, m[1] / q.target.msi}) {
        const double l = std::abs(std::log(r));
        // Least squares in log ratio, plus a steep penalty beyond ±15 % so that no single point
        // leaves the ±20 % band the fit must hold (the sum alone trades the 0.1 s point away).
        e += l * l + 100.0 * std::pow(std::max(0.0, l - std::log(1.15)), 2);
      }
    }
    return e;
  };

  // Grid: k ∈ [1, 3], σb ∈ [1e-5, 0.03] m/s², τb ∈ [0.02, 500] s, log-spaced.
  std::array<double, 3> best{0.0, std::log(1e-4), std::log(1.0)};
  double best_cost = cost(best);
  constexpr int kGridK = 9, kGridS = 16, kGridT = 16;
  for (int i = 0; i < kGridK; ++i)
    for (int j = 0; j < kGridS; ++j)
      for (int l = 0; l < kGridT; ++l) {
        const std::array<double, 3> x{std::log(3.0) * i / (kGridK - 1),
                                      std::log(1e-5) + (std::log(0.03) - std::log(1e-5)) * j / (kGridS - 1),
                                      std::log(0.02) + (std::log(500.0) - std::log(0.02)) * l / (kGridT - 1)};
        const double c = cost(x);
        if (c < best_cost) {
          best_cost = c;
          best = x;
        }
      }

  // Nelder–Mead from the best grid point (standard coefficients 1, 2, 0.5, 0.5).
  std::array<std::array<double, 3>, 4> simplex;
  std::array<double, 4> values{};
  simplex[0] = best;
  for (int d = 0; d < 3; ++d) {
    simplex[d + 1] = best;
    simplex[d + 1][d] += (d == 0 ? 0.05 : 0.3);
  }
  for (int v = 0; v < 4; ++v) values[v] = cost(simplex[v]);
  for (int iter = 0; iter < 400; ++iter) {
    std::array<int, 4> order{0, 1, 2, 3};
    std::sort(order.begin(), order.end(), [&](int a, int b) { return values[a] < values[b]; });
    if (values[order[3]] - values[order[0]] < 1e-10) break;
    std::array<double, 3> centroid{};
    for (int v = 0; v < 3; ++v)
      for (int d = 0; d < 3; ++d) centroid[d] += simplex[order[v]][d] / 3.0;
    auto along = [&](double t) {
      std::array<double, 3> x{};
      for (int d = 0; d < 3; ++d) x[d] = centroid[d] + t * (simplex[order[3]][d] - centroid[d]);
      return x;
    };
    const auto xr = along(-1.0);
    const double fr = cost(xr);
    if (fr < values[order[0]]) {
      const auto xe = along(-2.0);
      const double fe = cost(xe);
      if (fe < fr) {
        simplex[order[3]] = xe;
        values[order[3]] = fe;
      } else {
        simplex[order[3]] = xr;
        values[order[3]] = fr;
      }
    } else if (fr < values[order[2]]) {
      simplex[order[3]] = xr;
      values[order[3]] = fr;
    } else {
      const auto xc = along(fr < values[order[3]] ? -0.5 : 0.5);
      const double fc = cost(xc);
      if (fc < std::min(fr, values[order[3]])) {
        simplex[order[3]] = xc;
        values[order[3]] = fc;
      } else {
        for (int v = 1; v < 4; ++v) {
          for (int d = 0; d < 3; ++d)
            simplex[order[v]][d] = simplex[order[0]][d] + 0.5 * (simplex[order[v]][d] - simplex[order[0]][d]);
          values[order[v]] = cost(simplex[order[v]]);
        }
      }
    }
  }
  const int winner = static_cast<int>(std::min_element(values.begin(), values.end()) - values.begin());
  best = simplex[winner];

  report.parameters.sensor = kFitted[sensor == "xs" ? 0 : sensor == "ls" ? 1 : 2].sensor;
  report.parameters.noise_scale = std::exp(best[0]);
  report.parameters.bias_instability = std::exp(best[1]);
  report.parameters.bias_tau_s = std::exp(best[2]);
  report.cost = values[winner];
  const SensorProfile p = profile_of(best);
  for (const auto& q : prepared) {
    const auto m = model_of(p, q);
    report.targets.push_back(q.target);
    report.model.push_back(m);
    for (int i = 0; i < 2; ++i) {
      const double r = m[i] / (i == 0 ? q.target.cms : q.target.msi);
      if (std::abs(std::log(r)) > std::abs(std::log(report.worst_ratio))) report.worst_ratio = r;
    }
  }
  return report;
}

}  // namespace gaitd::core::sim
