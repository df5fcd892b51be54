#pragma once
// The text of tests/data/paper/*.csv, compiled into gaitd_core by core/sim/CMakeLists.txt
// (paper_data.cpp.in): nothing reads data files at run time. Parsed by paper_tables.hpp only.
#include <string_view>

namespace gaitd::core::sim::paper_data {

extern const std::string_view kTable2;      // table2_experiments.csv
extern const std::string_view kTable5;      // table5_peaks.csv
extern const std::string_view kTableA1;     // tableA1_static_rms_mm.csv
extern const std::string_view kTablesA2A7;  // tablesA2_A7_motion_rms_cm.csv

}  // namespace gaitd::core::sim::paper_data
