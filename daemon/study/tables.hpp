#pragma once
// The reproduction's tables: Markdown (stdout, tables.md, the HTML report's tables) and the CSV
// files, ours next to the paper's values with the ratio.
#include <string>

#include "core/expected.hpp"
#include "core/sim/paper_tables.hpp"
#include "daemon/study/reproduce.hpp"

namespace gaitd::study {

// Why the 40 cm (Experiments 5–8) errors are far below the paper's, for the tables and the report
// (docs/VALIDATION.md "What does not match").
extern const char* const kLargeRangeNote;

// CSV files (static.csv, motion.csv, peaks.csv, fits.csv) and tables.md in `dir` (created).
Expected<void> write_tables(const Reproduction& result, const PaperTables& paper, const std::string& dir);
std::string markdown_tables(const Reproduction& result, const PaperTables& paper);

}  // namespace gaitd::study
