#pragma once
// `gaitctl analyze --report`: a self-contained HTML report (inline SVG, inline CSS, no scripts, no
// external assets). How to read it: docs/REPORT.md. (The paper reproduction's report is
// daemon/study/reproduction_report.hpp.)
#include <string>
#include <vector>

#include "core/expected.hpp"
#include "daemon/offline/analyzer.hpp"

namespace gaitd::offline {

// What the analysis report says about where its numbers come from (its header): a report is filed
// in a lab notebook, so it names the input, the devices and sensors, the configuration, the
// software and the date.
struct AnalysisReportInfo {
  std::string input;                      // the capture or raw file analysed
  std::string config_source;              // where the [pipeline] came from ("the capture's metadata", a file)
  core::PipelineConfig pipeline;          // the settings used
  std::string pipeline_toml;              // the same as a [pipeline] table ("" = not shown)
  std::vector<core::StreamInfo> streams;  // as the drivers described them (Analyzer::stream_infos())
  std::string recording_name, recording_start, recording_host, recording_release;  // the capture header
  std::string generated;                  // ISO-8601 UTC of the analysis ("" = now)
  std::size_t max_profile_segments = 12;  // per stream, segments drawn with their profiles
  std::vector<AnalyzedBout> bouts;        // gait mode: the bouts that ended (Analyzer::bouts())
};

// `gaitctl analyze --report`, one section per function in report.cpp (a section for a new kind of
// result is one more): the header (input, recording, devices, streams, configuration, software,
// date), the quality-flag legend, then per stream the mean ± SD of every method; in gait mode the
// strides (mean ± SD, the bouts, each stride's trajectory from above — chained into the walk's path —
// and from the side, the stride table); distances per segment, the mean motion acceleration ±2σ, the
// displacement profiles of the first segments (saying how many of how many; needs
// Analyzer::keep_segments(true)) and the segment table.
std::string render_analysis_report(const std::vector<AnalyzedSegment>& segments, const AnalysisReportInfo& info);

// Writes the report (kIo naming the file on failure).
Expected<void> write_report_file(const std::string& path, const std::string& html);

}  // namespace gaitd::offline
