#pragma once
// `gaitctl reproduce --paper`: the seed paper's experiments run through the full stack — the core
// simulator inside each family's emulator produces device bytes, the family's real Driver runs its
// handshake over an EmulatedTransport in simulated time (drivers/transport/emulated_transport.hpp),
// its Session decodes the stream, and the daemon's StreamPipeline calibrates, segments and estimates.
// This header is the study's options and results and reproduce_paper(), which runs both studies:
//   §4.1 static (static_study.hpp): long rest recordings of XS, LS, WR cut into fixed windows τ
//        (Table A1 analogue), with the analytic static model (core/sim/paper_fit.hpp) next to the
//        simulated values, and the fit RMS² = a·t³ on τ ∈ {0.2, 0.4, 0.8, 1.6} s.
//   §4.2 motion (motion_study.hpp): Table 2 experiments 1–8, N strokes per experiment and sensor,
//        signed errors against the simulator's ground truth (Tables A2–A7 analogue: RMS, mean and
//        SD separately), mean acceleration peaks in the motion direction (Table 5 analogue), flags.
// The devices and runs: harness.hpp; the paper's tables: core/sim/paper_tables.hpp; the Markdown and CSV
// output: tables.hpp; the HTML report: reproduction_report.hpp; the command: command.hpp.
// RMS is the ordinary sqrt(mean(e²)); the seed's Eq. 3 writes a 1/M outside the square root, a typo
// (it would shrink with M; its own tables do not).
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "core/estimate/method.hpp"
#include "core/expected.hpp"
#include "core/sim/paper_tables.hpp"

namespace gaitd::study {

// The paper's tables are the simulator's (its paper scenario builds its strokes from them).
using core::sim::kPaperMethods;
using core::sim::load_paper_tables;
using core::sim::PaperTables;

struct ReproduceOptions {
  int repetitions = 50;  // strokes per experiment and sensor
  std::uint64_t seed = 1;
  std::string profile = "paper-fit";  // "paper-fit" | "datasheet" (Table 3 only)
  std::vector<std::string> sensors = {"xs", "ls", "wr"};
  std::vector<int> experiments = {1, 2, 3, 4, 5, 6, 7, 8};
  std::vector<double> windows_s = {0.1, 0.2, 0.4, 0.8, 1.6, 2.0, 3.0, 4.0};
  double static_duration_s = 600.0;    // device time of rest per sensor, in all
  std::size_t static_recordings = 10;  // independent recordings it is split into (own calibration each)
  bool run_static = true;
  bool run_motion = true;
  std::size_t traces_per_cell = 3;  // segments per (sensor, experiment) kept with profiles (Figure 7)
};

// Signed errors (m): mean, SD (population) and RMS, RMS² = mean² + SD².
struct ErrorStats {
  std::size_t n = 0;
  double mean = 0.0, sd = 0.0, rms = 0.0;
  static ErrorStats of(const std::vector<double>& errors);
};

struct StaticCell {
  std::string sensor;
  double window_s = 0.0;
  std::size_t windows = 0;              // fixed windows measured
  std::array<ErrorStats, 5> methods{};  // final displacement (truth 0)
  std::array<double, 5> model{};        // analytic prediction (m); NaN where none (OFI)
};

struct CubicFit {  // RMS² = a·t³ on τ ∈ {0.2, 0.4, 0.8, 1.6} s (seed §4.1)
  std::string sensor;
  core::Method method = core::Method::kCms;
  double a_mm2_s3 = 0.0;        // ours
  double sse_mm2 = 0.0;         // Σ (RMS − sqrt(a·t³))² over the four points, mm²
  double paper_a_mm2_s3 = 0.0;  // the same fit on Table A1
};

struct MotionCell {
  std::string sensor;
  int experiment = 0;
  double distance_m = 0.0;                                // |D|
  double duration_s = 0.0;                                // mean segment duration
  std::array<ErrorStats, 5> methods{};                    // e = sign(D)·D̂ − |D|
  std::size_t strokes = 0;                                // ground-truth strokes expected in the run
  std::size_t matched = 0;                                // segments matched to a stroke (used for the statistics)
  std::size_t spurious = 0;                               // segments matching no stroke
  std::size_t saturated = 0, bandwidth = 0, invalid = 0;  // flagged matched segments
  double peak_acc = 0.0;                                  // mean peak in the motion direction, m/s² (> 0)
  double peak_dec = 0.0;                                  // mean deceleration peak in the motion direction (< 0)
  double true_peak_acc = 0.0, true_peak_dec = 0.0;        // simulator ground truth
  double ofi_fc = 0.0;                                    // OFI cut-off chosen on the calibration segment (Hz)
};

// One segment with every method's displacement profile along the motion (Figure 7).
struct ProfileTrace {
  std::string sensor;
  int experiment = 0;
  double fs = 0.0;
  double distance_m = 0.0;                      // signed truth
  std::vector<double> acc;                      // motion acceleration along the axis, m/s²
  std::vector<double> truth;                    // true displacement since segment start, m
  std::array<std::vector<double>, 5> profiles;  // kPaperMethods order, m
};

// Mean and SD over repetitions of the motion-direction acceleration (Figure 8), aligned on the
// segment start.
struct AccelEnvelope {
  std::string sensor;
  int experiment = 0;
  double fs = 0.0;
  std::vector<double> mean, sd;  // m/s²
  std::size_t segments = 0;
};

struct Reproduction {
  ReproduceOptions options;
  std::vector<StaticCell> statics;
  std::vector<CubicFit> fits;
  std::vector<MotionCell> motion;
  std::vector<ProfileTrace> traces;
  std::vector<AccelEnvelope> envelopes;
  // Sensors whose measured rest noise (orientation calibration) does not match the requested
  // profile: the emulator did not honour EmulatorConfig::profile.
  std::vector<std::string> profile_mismatch;
  std::vector<std::string> notes;  // what happened that a reader must know (unmatched strokes, …)
  double wall_seconds = 0.0;
};

using Progress = std::function<void(std::string_view)>;

// Errors: unknown sensor/profile, a driver or emulator that is not available, a handshake failure.
Expected<Reproduction> reproduce_paper(const ReproduceOptions& options, const Progress& progress = {});

}  // namespace gaitd::study
