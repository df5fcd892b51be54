#pragma once
// The seed paper's tables (tests/data/paper/*.csv, compiled into the binary): parsed once, looked up
// by sensor, integration window and experiment. Table 2 (experiments), Table 5 (acceleration peaks),
// Table A1 (static RMS) and Tables A2–A7 (motion RMS).
#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "core/estimate/method.hpp"
#include "core/expected.hpp"

namespace gaitd::study {

// The paper's five methods, in its column order (LRI is the multiplicative reset of METHODS.md).
inline constexpr std::array<core::Method, 5> kPaperMethods = {
    core::Method::kCms, core::Method::kLri, core::Method::kMsi, core::Method::kOfi, core::Method::kDdi};

struct PaperTables {
  struct Static {  // Table A1
    double window_s = 0.0;
    std::string sensor;             // "xs", "ls", "wr"
    std::array<double, 5> rms_m{};  // kPaperMethods order
  };
  struct Motion {  // Tables A2–A7
    std::string sensor;
    int experiment = 0;  // the Table 2 experiment of that row
    double time_s = 0.0;
    std::array<double, 5> rms_m{};
  };
  struct Experiment {  // Table 2
    int id = 0;
    double distance_m = 0.0, speed_m_s = 0.0, nominal_s = 0.0, effective_s = 0.0;
  };
  struct Peaks {  // Table 5
    std::string sensor;
    std::array<double, 8> max{}, min{};  // m/s², experiments 1–8
  };
  std::vector<Static> statics;
  std::vector<Motion> motion;
  std::vector<Experiment> experiments;
  std::vector<Peaks> peaks;

  const Static* find_static(std::string_view sensor, double window_s) const;
  const Motion* find_motion(std::string_view sensor, int experiment) const;
  const Experiment* find_experiment(int id) const;
  const Peaks* find_peaks(std::string_view sensor) const;
};

// Parses the embedded CSVs (kCorrupt naming the table and line on a malformed row).
Expected<PaperTables> load_paper_tables();

}  // namespace gaitd::study
