// gaitctl export CAPTURE --format xdf --output FILE.xdf [--config FILE] [--no-progress]
// A capture as the file format of the lab's other recorders (docs/EXPORT.md).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "daemon/config/config.hpp"
#include "daemon/gaitctl/command.hpp"
#include "daemon/gaitctl/offline_options.hpp"
#include "daemon/offline/capture_feed.hpp"
#include "daemon/offline/xdf_export.hpp"

namespace gaitd::gaitctl {
namespace {

struct ExportCliOptions {
  std::string input;
  std::string format = "xdf";
  std::string output;
  std::string config;
  bool no_progress = false;
};

int fail(int code, const std::string& message) {
  std::fprintf(stderr, "gaitctl export: %s\n", message.c_str());
  return code;
}

// The FileHeader's extra elements: the recording's wall-clock start, and the CLOCK_MONOTONIC /
// CLOCK_REALTIME pair the capture recorded (so wall time follows from the stamps).
std::string file_header_xml(const proto::capture::CaptureHeader& header) {
  std::string xml;
  if (!header.start.empty()) xml += "<datetime>" + offline::xml_text(header.start) + "</datetime>";
  xml += "<gaitd><release>" + offline::xml_text(header.release) + "</release><recording>" +
         offline::xml_text(header.name) + "</recording><host>" + offline::xml_text(header.host) + "</host>";
  const auto meta = nlohmann::json::parse(header.metadata_json, nullptr, false);
  if (meta.is_object() && meta.contains("clock") && meta["clock"].is_object()) {
    const auto& clock = meta["clock"];
    if (clock.contains("monotonic_ns") && clock["monotonic_ns"].is_number_integer() && clock.contains("realtime_ns") &&
        clock["realtime_ns"].is_number_integer())
      xml += "<clock><monotonic_ns>" + std::to_string(clock["monotonic_ns"].get<std::int64_t>()) +
             "</monotonic_ns><realtime_ns>" + std::to_string(clock["realtime_ns"].get<std::int64_t>()) +
             "</realtime_ns></clock>";
  }
  return xml + "</gaitd>";
}

int run_export(const ExportCliOptions& o) {
  auto capture = offline::CaptureFeed::open(o.input);
  if (!capture) return fail(kExitInput, capture.error().message);
  core::PipelineConfig pipeline;
  try {
    if (!o.config.empty())
      pipeline = daemon::load_config_file(o.config).pipeline;
    else if (auto recorded = capture_pipeline((*capture)->header().metadata_json, o.input))
      pipeline = *recorded;
  } catch (const daemon::ConfigFileError& e) {
    return fail(kExitInput, e.what());
  } catch (const std::exception& e) {
    return fail(o.config.empty() ? kExitInput : kExitUsage, e.what());
  }
  auto writer = offline::XdfWriter::create(o.output, file_header_xml((*capture)->header()));
  if (!writer) return fail(kExitRuntime, writer.error().message);
  offline::XdfExporter exporter(pipeline, **writer);
  exporter.set_progress(Progress::for_input((*capture)->size(), o.no_progress));
  auto summary = exporter.run(**capture);
  // What was read up to damage is still a valid file: finish it, then say where reading stopped.
  auto finished = (*writer)->finish();
  if (!finished) return fail(kExitRuntime, finished.error().message);
  if (!summary)
    return fail(summary.error().code == Errc::kUnsupported ? kExitUsage : kExitInput, summary.error().message);
  std::fprintf(stderr, "gaitctl export: %s: %llu streams, %llu samples, %llu distances, %llu marks\n", o.output.c_str(),
               static_cast<unsigned long long>(summary->streams), static_cast<unsigned long long>(summary->samples),
               static_cast<unsigned long long>(summary->distances), static_cast<unsigned long long>(summary->marks));
  return kExitOk;
}

Run setup(CLI::App& sub, const GlobalOptions& /*global*/) {
  auto o = std::make_shared<ExportCliOptions>();
  sub.add_option("capture", o->input, "a capture (.gaitcap; a rotated recording from its first file)")->required();
  sub.add_option("--format", o->format, "xdf (the file format of LabRecorder / the Lab Streaming Layer)")
      ->check(CLI::IsMember({"xdf"}));
  sub.add_option("--output", o->output, "the file to write (replaced if it exists)")->required();
  sub.add_option("--config", o->config, "gaitd.toml whose [pipeline] to use (default: the capture's own)");
  sub.add_flag("--no-progress", o->no_progress, "no progress bar on stderr");
  return [o] { return run_export(*o); };
}

}  // namespace

extern const Command kExportCommand;
const Command kExportCommand{"export",
                             "offline: a capture as an XDF file (host-time stamps, DISTANCE and mark markers)", &setup};

}  // namespace gaitd::gaitctl
