#pragma once
// The `paper-fit` sensor profiles: Table 3 plus the error the datasheets omit, fitted so that the
// static CMS and MSI columns of the seed paper's Table A1 are matched (docs/VALIDATION.md §"paper-fit").
//
// Why a fit at all: with the datasheet noise alone (Table 3), the simulated static errors fall short
// of Table A1 in two distinct ways. (1) Even at 0.1 s, where no slow drift matters and MSI removes any
// constant, MSI is 1.4× (XS, WR) to 1.9× (LS) the datasheet prediction: the white level itself is
// higher than σc says (the paper notes the bandwidth is "not clearly defined", §3). (2) CMS grows
// faster than t³ (its ratio to the prediction rises from 1.5 to 1.9 for XS and 2.3 to 4.9 for LS over
// 0.1–2 s) while MSI does not: a slowly varying bias, which MSI removes and CMS integrates twice.
// A third effect needs no parameter: the calibration's 1 s mean of the noise is frozen into |g|, a
// residual bias that CMS integrates to ≈ b·T²/2 and MSI removes.
// So the fit has three parameters per sensor: an effective noise-density factor k (σc → k·σc), and a
// first-order Gauss–Markov bias instability (σb, τb). The "residual bias" of a window — the bias
// left after orientation calibration, which removed the bias of its 1 s window by measuring |g| —
// is not a free parameter in this stack: it is the Gauss–Markov bias's change since calibration,
// and the model below computes it exactly for the windows the reproduction uses.
//
// The model (static_error_model) is analytic and linear-Gaussian: D = Σ c[k]·a[k] with the estimator
// weights c of core/estimate/noise.hpp, and the acceleration error after calibration
//   e[k] = w[k] + q[k] + g[k] − (ḡ_cal + w̄_cal)
// (white band-limited AR(1) noise w, quantisation q, Gauss–Markov bias g, their means over the
// calibration window), so E[D²] has a closed form per window; the windows of one run are averaged
// in O(N) with a geometric series. The reproduction's Monte Carlo (through the full stack) checks it.
#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "core/estimate/method.hpp"
#include "core/expected.hpp"
#include "core/sim/sensor_model.hpp"

namespace gaitd::core::sim {

struct PaperFitParameters {
  std::string_view sensor;        // "xs", "ls", "wr"
  double noise_scale = 1.0;       // k: effective noise density = k·σc (Table 3)
  double bias_instability = 0.0;  // σb, m/s² (1σ of the Gauss–Markov bias)
  double bias_tau_s = 1.0;        // τb, s
};

// The committed fit (computed by `gaitctl reproduce --fit-profiles`, see docs/VALIDATION.md).
// kInvalidArgument for a sensor other than xs, ls, wr.
Expected<PaperFitParameters> paper_fit_parameters(std::string_view sensor);

// Applies parameters to the datasheet profile of their sensor (sensor_profile("<id>:noise")).
Expected<SensorProfile> apply_paper_fit(const PaperFitParameters& parameters);

// The datasheet profile with the committed fit: what core::sim::sensor_profile("<id>:paper-fit")
// returns.
Expected<SensorProfile> paper_fit_profile(std::string_view sensor);

// Geometry of one recording of the static experiment as the reproduction runs it: the orientation
// calibration on its first `calib_window_s`, then consecutive fixed windows. The default is one of
// the reproduction's default 10 recordings of 600 s of rest in all.
struct StaticLayout {
  double calib_window_s = 1.0;
  double duration_s = 60.0;  // device time of the recording after its first sample
};

// Number of consecutive windows of `window_s` (n = round(window_s·fs) intervals, n + 1 samples
// each) after the calibration window, as the fixed segmenter cuts them.
std::size_t static_window_count(const StaticLayout& layout, double window_s, double fs);

// Predicted RMS of the final displacement (m) of `method` over the windows of one static recording
// (cms, lri, msi or ddi; OFI depends on its searched cut-off and is only simulated).
// Errors: kInvalidArgument for an unusable profile, window or method.
Expected<double> static_error_model(const SensorProfile& profile, Method method, double window_s,
                                    const StaticLayout& layout);

// The static CMS and MSI values of Table A1 for one sensor, t ≤ t_max.
struct StaticTarget {
  double window_s = 0.0;
  double cms = 0.0;  // m
  double msi = 0.0;  // m
};

struct FitReport {
  PaperFitParameters parameters;
  double cost = 0.0;         // Σ log²(model / paper) over the targets
  double worst_ratio = 1.0;  // model / paper farthest from 1
  std::vector<StaticTarget> targets;
  std::vector<std::array<double, 2>> model;  // per target: CMS, MSI (m)
  std::size_t evaluations = 0;
};

// Fits (k, σb, τb) for one sensor: a log-spaced grid, then Nelder–Mead on log parameters, minimising
// Σ log²(model/paper) plus a steep penalty on any point beyond ±15 %, over the targets (CMS and MSI).
// Deterministic.
Expected<FitReport> fit_paper_profile(std::string_view sensor, const std::vector<StaticTarget>& targets,
                                      const StaticLayout& layout);

}  // namespace gaitd::core::sim
