// gaitctl simulate --scenario SCENARIO --device FAMILY (a live registry family) [--seed N] [--model M]
//                  [--profile P] [--duration S] [--rate HZ] (--output CAPTURE | --raw FILE) [--force]
// An emulated device session, driven by the real driver in simulated time, saved as a capture
// (both directions, with times) or as the raw bytes the device sent.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "daemon/config/export.hpp"
#include "daemon/gaitctl/command.hpp"
#include "daemon/config/export.hpp"
#include "daemon/offline/simulate.hpp"
#include "drivers/registry.hpp"
#include "drivers/transport/port.hpp"
#include "gaitd_version.hpp"
#include "proto/capture/writer.hpp"

namespace gaitd::gaitctl {
namespace {

struct SimulateCliOptions {
  std::string scenario = "paper";
  std::string device;
  std::uint64_t seed = 1;
  std::string model;
  std::string profile;
  double duration = 0.0;
  double rate = 0.0;
  std::string output;
  std::string raw;
  bool force = false;
};

int fail(int code, const std::string& message) {
  std::fprintf(stderr, "gaitctl simulate: %s\n", message.c_str());
  return code;
}

int run_simulate(const SimulateCliOptions& o) {
  offline::SimulateRequest request;
  request.device.driver = o.device;
  request.device.port = "emulate:" + o.scenario;
  request.device.rate_hz = o.rate;
  request.emulator.scenario = o.scenario;
  request.emulator.seed = o.seed;
  request.emulator.model = o.model;
  request.emulator.profile = o.profile;
  request.emulator.repeat = true;
  request.duration_s = o.duration;
  core::PipelineConfig pipeline;
  if (offline::walk_scenario(o.scenario)) {
    // The walker's feet, as `gaitd --simulate=walk` puts them (offline::simulated_devices): a
    // foot-worthy sensor (±16 g, gyro) at its rate, and the pipeline in gait mode along the
    // direction of travel, recorded in the capture so that `gaitctl analyze` finds strides.
    for (const drivers::DeviceConfig& walker : offline::simulated_devices(o.scenario)) {
      if (walker.driver != o.device) continue;
      auto emulated = drivers::parse_emulated_port(walker.port);
      if (!emulated) return fail(kExitRuntime, emulated.error().message);
      if (o.model.empty()) request.emulator.model = emulated->model;
      request.emulator.sensor = emulated->sensor;
      if (o.rate <= 0.0) request.device.rate_hz = walker.rate_hz;
      request.device.sensors = walker.sensors;
      request.device.family = walker.family;
    }
    pipeline.segmentation.mode = core::SegmentationMode::kGait;
    pipeline.axis = core::Axis::kTravel;
  }

  // An existing file is not replaced silently (the capture writer would pick name-1.gaitcap), and
  // not overwritten without --force.
  for (const std::string& file : {o.output, o.raw}) {
    if (file.empty() || file == "-") continue;
    std::error_code ec;
    if (!std::filesystem::exists(file, ec)) continue;
    if (!o.force) return fail(kExitUsage, file + " exists (--force overwrites it)");
    if (!std::filesystem::remove(file, ec) && ec) return fail(kExitRuntime, file + ": cannot remove: " + ec.message());
  }

  offline::ByteCallback in, out;
  std::FILE* raw = nullptr;
  std::unique_ptr<proto::capture::CaptureWriter> writer;
  Error write_error;
  if (!o.raw.empty()) {
    raw = o.raw == "-" ? stdout : std::fopen(o.raw.c_str(), "wb");
    if (raw == nullptr) return fail(kExitRuntime, o.raw + ": cannot write");
    in = [&](std::int64_t, std::span<const std::uint8_t> bytes) { std::fwrite(bytes.data(), 1, bytes.size(), raw); };
  } else {
    std::filesystem::path path(o.output);
    proto::capture::WriterOptions wo;
    wo.directory = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
    wo.base_name = path.extension() == ".gaitcap" ? path.stem().string() : path.filename().string();
    proto::capture::CaptureMetadata meta;
    meta.release = kRelease;
    meta.host = "gaitctl-simulate";
    meta.name = wo.base_name;
    meta.start = std::chrono::system_clock::now();
    nlohmann::json devices = nlohmann::json::array();
    devices.push_back({{"index", 0}, {"driver", o.device}, {"port", request.device.port}});
    meta.devices_json = devices.dump();
    nlohmann::json config;
    config["pipeline_toml"] = daemon::export_pipeline_toml(pipeline);
    config["simulate"] = {{"scenario", o.scenario},
                          {"seed", o.seed},
                          {"model", request.emulator.model},
                          {"sensor", request.emulator.sensor},
                          {"profile", o.profile}};
    meta.config_json = config.dump();
    auto created = proto::capture::CaptureWriter::create(wo, meta, core::SteadyClock::instance());
    if (!created) return fail(kExitRuntime, created.error().message);
    writer = std::move(*created);
    proto::capture::DeviceRecord device;
    device.index = 0;
    device.driver = o.device;
    device.port = request.device.port;
    if (auto r = writer->device_added(device, 0); !r) return fail(kExitRuntime, r.error().message);
    in = [&](std::int64_t t, std::span<const std::uint8_t> bytes) {
      if (auto r = writer->bytes_in(0, t, bytes); !r && write_error.code == Errc::kOk) write_error = r.error();
    };
    out = [&](std::int64_t t, std::span<const std::uint8_t> bytes) {
      if (auto r = writer->bytes_out(0, t, bytes); !r && write_error.code == Errc::kOk) write_error = r.error();
    };
  }
  auto result = offline::simulate_session(request, in, out);
  if (raw != nullptr && raw != stdout) std::fclose(raw);
  if (!result) return fail(kExitRuntime, result.error().message);
  if (writer) {
    if (auto closed = writer->close(); !closed && write_error.code == Errc::kOk) write_error = closed.error();
    if (write_error.code != Errc::kOk) return fail(kExitRuntime, write_error.message);
    std::fprintf(stderr, "gaitctl simulate: %s: %s, %llu samples, %.1f s, %llu bytes from the device\n",
                 writer->stats().file.c_str(), result->device_id.c_str(),
                 static_cast<unsigned long long>(result->samples), result->device_seconds,
                 static_cast<unsigned long long>(result->bytes_in));
  }
  return kExitOk;
}

Run setup(CLI::App& sub, const GlobalOptions& /*global*/) {
  auto o = std::make_shared<SimulateCliOptions>();
  sub.add_option("--scenario", o->scenario,
                 "static, paper, paper:expN (N = 1..8), vcom, strokes[:…], walk[:foot|shank|trunk][:…] "
                 "(docs/SIMULATOR.md; walk: a foot-worthy sensor and gait mode, as gaitd --simulate=walk)")
      ->required();
  sub.add_option("--device", o->device, "device family to emulate")
      ->required()
      ->check(CLI::IsMember(drivers::driver_names(drivers::Families::kLive)));
  sub.add_option("--seed", o->seed, "simulator seed (default 1)");
  sub.add_option("--model", o->model,
                 "emulator model (xsens-mti: mti-100 | mti-legacy; shimmer3: shimmer3-ls | shimmer3-bts)");
  sub.add_option("--profile", o->profile, "sensor profile variant: '' (default), datasheet, paper-fit, noise");
  sub.add_option("--duration", o->duration, "device seconds to record (default: one scenario period)");
  sub.add_option("--rate", o->rate, "sampling rate to configure (Hz; default: the driver's)");
  auto* output = sub.add_option("--output", o->output, "write a capture (.gaitcap)");
  auto* raw = sub.add_option("--raw", o->raw, "write the raw bytes the device sent (- for stdout)");
  output->excludes(raw);
  sub.add_flag("--force", o->force, "overwrite the --output or --raw file if it exists");
  sub.callback([output, raw] {
    if (output->count() == 0 && raw->count() == 0) throw CLI::RequiredError("--output or --raw");
  });
  return [o] { return run_simulate(*o); };
}

}  // namespace

extern const Command kSimulateCommand;
const Command kSimulateCommand{"simulate", "record an emulated device session as a capture or raw bytes", &setup};

}  // namespace gaitd::gaitctl
