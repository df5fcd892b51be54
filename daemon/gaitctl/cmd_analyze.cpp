// gaitctl analyze CAPTURE|RAWFILE|FILE.csv [--driver D|csv] [--config FILE] [--methods all|cms,msi,…]
//                 [--format csv|jsonl] [--samples] [--output FILE] [--bouts FILE] [--report FILE.html]
// The daemon's own decoding and pipeline, offline: one row per segment and method; in gait mode one
// row per bout too (docs/REPORT.md "Rows").
#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "daemon/config/config.hpp"
#include "daemon/config/export.hpp"
#include "daemon/gaitctl/command.hpp"
#include "daemon/gaitctl/offline_options.hpp"
#include "daemon/offline/analyzer.hpp"
#include "daemon/offline/capture_feed.hpp"
#include "daemon/offline/csv_feed.hpp"
#include "daemon/offline/raw_file_feed.hpp"
#include "daemon/offline/report.hpp"
#include "drivers/registry.hpp"
#include "gaitd_version.hpp"

namespace gaitd::gaitctl {
namespace {

struct AnalyzeCliOptions {
  std::string input;
  std::string driver;
  std::string config;
  std::string methods = "all";
  std::string format = "csv";
  bool samples = false;
  std::string output;
  std::string bouts;
  std::string report;
  bool no_progress = false;
  RawStreamOptions raw;
  CsvCliOptions csv;
};

int fail(int code, const std::string& message) {
  std::fprintf(stderr, "gaitctl analyze: %s\n", message.c_str());
  return code;
}

int run_analyze(const AnalyzeCliOptions& o) {
  offline::AnalyzeOptions options;
  options.format = o.format == "jsonl" ? offline::RowFormat::kJsonl : offline::RowFormat::kCsv;
  options.samples = o.samples;
  if (o.samples && options.format != offline::RowFormat::kJsonl)
    return fail(kExitUsage, "--samples needs --format jsonl");
  if (o.methods != "all") {
    core::MethodSet set;
    std::stringstream list(o.methods);
    std::string name;
    while (std::getline(list, name, ',')) {
      const auto m = core::parse_method(name);
      if (!m) return fail(kExitUsage, "--methods: unknown method '" + name + "' (cms, lri, lra, msi, ofi, ddi, all)");
      set.insert(*m);
    }
    if (set.empty()) return fail(kExitUsage, "--methods: no method given");
    options.methods = set;
  }

  std::unique_ptr<offline::Feed> feed;
  std::string pipeline_source = "the defaults";
  proto::capture::CaptureHeader recording;  // for the report; empty for a raw stream
  if (o.driver == "csv") {
    auto csv = csv_options(o.csv, o.input);
    if (!csv) return fail(csv.error().code == Errc::kInvalidArgument ? kExitUsage : kExitInput, csv.error().message);
    auto opened = offline::CsvFeed::open(o.input, *csv);
    if (!opened) return fail(kExitInput, opened.error().message);
    feed = std::move(*opened);
  } else if (!o.driver.empty()) {
    options.host_times = false;  // a raw file's feed invents arrival times from the byte count
    auto session = session_options(o.raw, o.driver);
    if (!session) return fail(kExitUsage, session.error().message);
    auto raw = offline::RawFileFeed::open(o.input, o.driver, *session);
    if (!raw) return fail(kExitInput, raw.error().message);
    feed = std::move(*raw);
  } else {
    auto capture = offline::CaptureFeed::open(o.input);
    if (!capture)
      return fail(kExitInput, capture.error().message + " (a raw device stream needs --driver " +
                                  drivers::driver_list(drivers::Families::kAll, "|") + ")");
    // Re-run with the settings the capture was recorded with, unless --config says otherwise.
    if (o.config.empty()) {
      try {
        if (auto recorded = capture_pipeline((*capture)->header().metadata_json, o.input)) {
          options.pipeline = *recorded;
          pipeline_source = "the capture's metadata";
        }
      } catch (const std::exception& e) {
        return fail(kExitInput, e.what());
      }
    }
    recording = (*capture)->header();
    feed = std::move(*capture);
  }
  if (!o.config.empty()) {
    try {
      options.pipeline = daemon::load_config_file(o.config).pipeline;
      pipeline_source = o.config;
    } catch (const daemon::ConfigFileError& e) {
      return fail(kExitInput, e.what());
    } catch (const std::exception& e) {
      return fail(kExitUsage, e.what());
    }
  }

  std::ofstream file;
  if (!o.output.empty()) {
    file.open(o.output, std::ios::binary | std::ios::trunc);
    if (!file) return fail(kExitRuntime, o.output + ": cannot write");
  }
  std::ostream& out = o.output.empty() ? std::cout : file;
  std::ofstream bouts;
  if (!o.bouts.empty()) {
    bouts.open(o.bouts, std::ios::binary | std::ios::trunc);
    if (!bouts) return fail(kExitRuntime, o.bouts + ": cannot write");
    options.bouts = &bouts;
  }
  if (options.samples) {
    // What the rows were computed with, so that a reader can recompute them from this output alone
    // (docs/REPORT.md "The rows"): the release, the input, and every [pipeline] setting, the rest
    // context and OFI constants among them. Only with --samples, whose readers take objects by their
    // `kind` already: a plain row stream stays one row per line.
    nlohmann::ordered_json header;
    header["kind"] = "analysis";
    header["gaitd"] = kRelease;
    header["input"] = o.input;
    header["driver"] = o.driver.empty() ? "capture" : o.driver;
    header["pipeline_source"] = pipeline_source;
    header["methods"] = o.methods;
    const core::PipelineConfig& p = options.pipeline;
    header["rest_context"] = {{"rest_before_s", p.segmentation.rest_before_s},
                              {"rest_after_s", p.segmentation.rest_after_s},
                              {"rest_block_s", p.segmentation.rest_block_s}};
    header["ofi"] = {{"closure_sigmas", p.ofi.closure_sigmas}, {"blend_sigmas", p.ofi.blend_sigmas}};
    header["pipeline_toml"] = daemon::export_pipeline_toml(p);
    out << header.dump() << '\n';
  }
  offline::Analyzer analyzer(options, out);
  analyzer.set_progress(Progress::for_input(feed->size(), o.no_progress));
  if (!o.report.empty()) analyzer.keep_segments(true);
  auto summary = analyzer.run(*feed);
  int code = kExitOk;
  if (!summary) {
    // Rows up to the damage are written; say where it stopped.
    std::fprintf(stderr, "gaitctl analyze: %s\n", summary.error().message.c_str());
    code = offline_exit_code(summary.error());
  }
  if (!o.report.empty()) {
    offline::AnalysisReportInfo info;
    info.input = o.input;
    info.config_source = pipeline_source;
    info.pipeline = options.pipeline;
    info.pipeline_toml = daemon::export_pipeline_toml(options.pipeline);
    info.streams = analyzer.stream_infos();
    info.recording_name = recording.name;
    info.recording_start = recording.start;
    info.recording_host = recording.host;
    info.recording_release = recording.release;
    info.bouts = analyzer.bouts();
    if (auto written = offline::write_report_file(o.report, offline::render_analysis_report(analyzer.segments(), info));
        !written)
      return fail(kExitRuntime, written.error().message);
  }
  if (!out) return fail(kExitRuntime, "write error on the output");
  if (bouts.is_open() && !bouts) return fail(kExitRuntime, "write error on " + o.bouts);
  // CSV has one table per file: the bouts are not lost silently.
  if (summary && summary->bouts > 0 && o.bouts.empty() && options.format == offline::RowFormat::kCsv)
    std::fprintf(stderr, "gaitctl analyze: %llu bout%s of walking not written (--bouts FILE writes them)\n",
                 static_cast<unsigned long long>(summary->bouts), summary->bouts == 1 ? "" : "s");
  return code;
}

Run setup(CLI::App& sub, const GlobalOptions& /*global*/) {
  auto o = std::make_shared<AnalyzeCliOptions>();
  sub.add_option("input", o->input, "a capture (.gaitcap), a raw device stream with --driver, or a CSV with --driver csv")
      ->required();
  // Every family's raw bytes (live links and Shimmer3 SD-card files), or another IMU's CSV.
  std::vector<std::string> choices = drivers::driver_names(drivers::Families::kAll);
  choices.push_back("csv");
  sub.add_option("--driver", o->driver,
                 "the input is a raw device byte stream of this family, or csv: another IMU's CSV file")
      ->check(CLI::IsMember(choices));
  sub.add_option("--config", o->config, "gaitd.toml whose [pipeline] to use (default: the capture's own)");
  sub.add_option("--methods", o->methods, "all, or a comma list of cms,lri,lra,msi,ofi,ddi");
  sub.add_option("--format", o->format, "csv (default) or jsonl")->check(CLI::IsMember({"csv", "jsonl"}));
  sub.add_flag("--samples", o->samples, "jsonl: each segment's motion acceleration and every method's profile");
  sub.add_option("--output", o->output, "write rows to FILE instead of stdout");
  sub.add_option("--bouts", o->bouts,
                 "gait mode: write one row per bout of walking to FILE (csv: needed to get them; jsonl: instead of "
                 "inline)");
  sub.add_option("--report", o->report, "also write a self-contained HTML report");
  sub.add_flag("--no-progress", o->no_progress, "no progress bar on stderr");
  add_raw_stream_options(sub, o->raw);
  add_csv_options(sub, o->csv);
  return [o] { return run_analyze(*o); };
}

}  // namespace

extern const Command kAnalyzeCommand;
const Command kAnalyzeCommand{"analyze", "offline: the daemon's pipeline on a capture or raw stream, per-segment rows",
                              &setup};

}  // namespace gaitd::gaitctl
