#pragma once
// The seed paper's tables, in one place: tests/data/paper/*.csv is the source, compiled into gaitd_core
// (core/sim/CMakeLists.txt generates paper_data.cpp from it) and parsed here. The paper scenario's
// strokes (scenario.cpp: Table 2 distances and times, Table 5 peaks) and the study's comparisons
// (daemon/study: Tables 2, 5, A1, A2–A7) read the same parse, so they cannot disagree.
#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "core/estimate/method.hpp"
#include "core/expected.hpp"

namespace gaitd::core::sim {

// The paper's five methods, in its column order (LRI is the multiplicative reset of METHODS.md).
inline constexpr std::array<Method, 5> kPaperMethods = {Method::kCms, Method::kLri, Method::kMsi, Method::kOfi,
                                                        Method::kDdi};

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

// The text of each CSV, named after its file in tests/data/paper.
struct PaperTableTexts {
  std::string_view table2;        // table2_experiments.csv
  std::string_view table5;        // table5_peaks.csv
  std::string_view table_a1;      // tableA1_static_rms_mm.csv
  std::string_view tables_a2_a7;  // tablesA2_A7_motion_rms_cm.csv
};

// kCorrupt naming the table (and the line) on a malformed row, or on a table whose shape is not the
// paper's: Table 2 without experiments 1–8 in order, Table 5 without one max and one min row for each
// of XS, LS and WR, Tables A2–A7 without a row per sensor and experiment, Table A1 without the
// a·t³ fit's windows.
Expected<PaperTables> parse_paper_tables(const PaperTableTexts& texts);
// The tables compiled into the binary (core/sim/paper_data.hpp).
Expected<PaperTables> load_paper_tables();
// The same, parsed once per process (thread-safe), for callers that look tables up often.
const Expected<PaperTables>& paper_tables();

}  // namespace gaitd::core::sim
