#pragma once
// Self-contained HTML reports (inline SVG, inline CSS, no scripts, no external assets) for
// `gaitctl reproduce --report` and `gaitctl analyze --report`. How to read them: docs/REPORT.md.
#include <string>
#include <vector>

#include "core/expected.hpp"
#include "daemon/offline/analyzer.hpp"
#include "daemon/offline/reproduce.hpp"

namespace gaitd::offline {

// The paper reproduction: Figures 4 (static RMS vs integration time per method, with the a·t³ fits),
// 5 (motion RMS vs time per sensor, short and large range), 7 (per-segment displacement profiles of
// every method), 8 (mean acceleration ±2σ), and the tables with the paper's values and ratios.
std::string render_reproduction_report(const Reproduction& result, const PaperTables& paper);

struct AnalysisReportInfo {
  std::string input;                      // the capture or raw file analysed
  std::string config;                     // a one-line description of the pipeline configuration
  std::size_t max_profile_segments = 12;  // per stream, segments drawn with their profiles
};

// `gaitctl analyze --report`: per stream, the segment table, every method's displacement profile of
// the first segments (needs Analyzer::keep_segments(true) and AnalyzeOptions::samples for the
// profiles), the mean motion acceleration ±2σ over the segments, and distances per segment.
std::string render_analysis_report(const std::vector<AnalyzedSegment>& segments, const AnalysisReportInfo& info);

// Writes the report (kIo naming the file on failure).
Expected<void> write_report_file(const std::string& path, const std::string& html);

}  // namespace gaitd::offline
