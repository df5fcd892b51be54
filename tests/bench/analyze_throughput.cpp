// analyze_throughput CAPTURE [--repeat R] [--dump FILE] [--dump-segments K]
// Offline analysis throughput (issue 5 §7), in-process and phase by phase, so a shortfall can be
// attributed: `read` (capture file → records: read, CRC, copy), `decode` (+ the drivers' Sessions,
// samples to a counting sink), `analyze` (+ the StreamPipeline per stream and the CSV rows, i.e.
// the whole of `gaitctl analyze`, rows into a counting buffer instead of a file). Each phase is a
// fresh pass over the file; the rate is samples per CPU second of this (single-threaded) process.
//
// --dump FILE writes the first K closed segments (the exact motion acceleration each method saw,
// its parameters and the C++ displacements) for analyze_numpy.py, which runs the NumPy reference
// on the very same segments; `estimators` then times the C++ estimators alone on those segments,
// the like-for-like figure to set beside NumPy's.
#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <streambuf>
#include <string>
#include <time.h>
#include <vector>

#include "core/pipeline/stream_pipeline.hpp"
#include "daemon/config/config.hpp"
#include "daemon/offline/analyzer.hpp"
#include "daemon/offline/capture_feed.hpp"
#include "daemon/offline/session_host.hpp"

namespace {

using namespace gaitd;

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double wall_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// VmHWM / VmRSS of this process, kB.
long status_kb(const char* key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  const std::size_t len = std::strlen(key);
  while (std::getline(in, line))
    if (line.compare(0, len, key) == 0) return std::strtol(line.c_str() + len + 1, nullptr, 10);
  return -1;
}

// Counts what the analyzer writes without a file system in the measurement.
class CountingBuf final : public std::streambuf {
 public:
  std::uint64_t bytes = 0;

 protected:
  int_type overflow(int_type c) override {
    if (c != traits_type::eof()) ++bytes;
    return traits_type::not_eof(c);
  }
  std::streamsize xsputn(const char*, std::streamsize n) override {
    bytes += static_cast<std::uint64_t>(n);
    return n;
  }
};

struct CountingSink final : offline::StreamSink {
  std::uint64_t samples = 0, streams = 0;
  void on_stream(std::size_t, const core::StreamInfo&) override { ++streams; }
  void on_sample(std::size_t, const core::RawSample&) override { ++samples; }
  void on_command(std::size_t, const core::StreamCommand&) override {}
};

// The pipeline settings gaitctl analyze would use for this capture (its metadata, else defaults).
core::PipelineConfig capture_pipeline(const offline::CaptureFeed& feed, const std::string& path) {
  const auto meta = nlohmann::json::parse(feed.header().metadata_json, nullptr, false);
  if (meta.is_object() && meta.contains("config") && meta["config"].is_object() &&
      meta["config"].contains("pipeline_toml") && meta["config"]["pipeline_toml"].is_string())
    return daemon::parse_config(meta["config"]["pipeline_toml"].get<std::string>(), path + " (metadata)").pipeline;
  return core::PipelineConfig{};
}

// Collects the first K closed segments: acceleration, parameters, C++ displacements.
struct DumpSink final : offline::StreamSink {
  struct Segment {
    core::EstimatorParams params;
    std::vector<core::Vec3> acc;
    std::array<core::Vec3, core::kMethodCount> displacement{};
  };
  core::PipelineConfig config;
  std::size_t limit = 0;
  std::vector<std::unique_ptr<core::StreamPipeline>> pipelines;
  std::vector<Segment> segments;
  struct NullEvents final : core::EventSink {
    void emit(const core::PipelineEvent&) override {}
  } events;

  void on_stream(std::size_t stream, const core::StreamInfo& info) override {
    if (pipelines.size() <= stream) pipelines.resize(stream + 1);
    auto p = core::StreamPipeline::create(static_cast<core::StreamId>(stream), info, config);
    if (!p) return;
    (*p)->set_segment_observer(
        [this](const core::SegmentResult& r, std::span<const core::Vec3> acc, const core::EstimatorParams& params) {
          if (segments.size() >= limit) return;
          const auto& ofi = r.estimates[static_cast<std::size_t>(core::Method::kOfi)];
          // Only segments where every method published a number: the comparison needs all six.
          for (const auto& e : r.estimates)
            if (!e.present || !e.finite) return;
          Segment s;
          s.params = params;
          s.params.ofi_fc = ofi.ofi_fc;
          s.acc.assign(acc.begin(), acc.end());
          // The displacement vectors are global-frame 3-D results of the same estimate() call the
          // numbers below time; recompute them here so the file holds exactly what estimate() gives.
          core::EstimatorWorkspace ws(acc.size());
          for (core::Method m : core::kAllMethods) {
            auto e = core::estimate(m, acc, s.params, ws);
            if (e) s.displacement[static_cast<std::size_t>(m)] = e->displacement;
          }
          segments.push_back(std::move(s));
        });
    pipelines[stream] = std::move(*p);
  }
  void on_sample(std::size_t stream, const core::RawSample& sample) override {
    if (stream < pipelines.size() && pipelines[stream] && segments.size() < limit)
      pipelines[stream]->process_sample(sample, events);
  }
  void on_command(std::size_t stream, const core::StreamCommand& command) override {
    if (stream < pipelines.size() && pipelines[stream]) pipelines[stream]->process_command(command, events);
  }
};

struct PhaseResult {
  double cpu = 0.0, wall = 0.0;
  std::uint64_t samples = 0, records = 0, bytes = 0, segments = 0, rows = 0;
};

void print_phase(const char* name, const PhaseResult& r) {
  std::printf("%-15s cpu %8.3f s  wall %8.3f s  records %10" PRIu64 "  samples %11" PRIu64 "  segments %7" PRIu64
              "  rows %8" PRIu64 "  %8.2f M samples/cpu-s  %7.1f MB/cpu-s\n",
              name, r.cpu, r.wall, r.records, r.samples, r.segments, r.rows,
              r.cpu > 0 ? 1e-6 * static_cast<double>(r.samples) / r.cpu : 0.0,
              r.cpu > 0 ? 1e-6 * static_cast<double>(r.bytes) / r.cpu : 0.0);
  std::fflush(stdout);
}

int fail(const std::string& message) {
  std::fprintf(stderr, "analyze_throughput: %s\n", message.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  std::string path, dump_path;
  std::size_t dump_segments = 400;
  int repeat = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--dump" && i + 1 < argc) {
      dump_path = argv[++i];
    } else if (arg == "--repeat" && i + 1 < argc) {
      repeat = std::max(1, std::stoi(argv[++i]));
    } else if (arg == "--dump-segments" && i + 1 < argc) {
      dump_segments = std::stoul(argv[++i]);
    } else if (path.empty() && arg[0] != '-') {
      path = arg;
    } else {
      std::fprintf(stderr, "usage: analyze_throughput CAPTURE [--repeat R] [--dump FILE] [--dump-segments K]\n");
      return 2;
    }
  }
  if (path.empty()) return fail("no capture given");

  // Each phase is a function returning its result or an error message, run `repeat` times; the
  // report gives the median and the best run (the machine is shared: the best is the least disturbed).
  std::string error;
  auto read_phase = [&]() -> std::optional<PhaseResult> {
    auto feed = offline::CaptureFeed::open(path);
    if (!feed) return error = feed.error().message, std::nullopt;
    PhaseResult r;
    offline::FeedRecord record;
    const double c0 = cpu_seconds(), w0 = wall_seconds();
    while (true) {
      auto more = (*feed)->next(record);
      if (!more) return error = more.error().message, std::nullopt;
      if (!*more) break;
      ++r.records;
    }
    r.cpu = cpu_seconds() - c0;
    r.wall = wall_seconds() - w0;
    r.bytes = (*feed)->size();
    return r;
  };
  auto decode_phase = [&]() -> std::optional<PhaseResult> {
    auto feed = offline::CaptureFeed::open(path);
    if (!feed) return error = feed.error().message, std::nullopt;
    CountingSink sink;
    offline::SessionHost host(sink);
    PhaseResult r;
    offline::FeedRecord record;
    const double c0 = cpu_seconds(), w0 = wall_seconds();
    while (true) {
      auto more = (*feed)->next(record);
      if (!more) return error = more.error().message, std::nullopt;
      if (!*more) break;
      ++r.records;
      if (auto applied = host.apply(record); !applied) return error = applied.error().message, std::nullopt;
    }
    r.cpu = cpu_seconds() - c0;
    r.wall = wall_seconds() - w0;
    r.samples = sink.samples;
    r.bytes = (*feed)->size();
    return r;
  };
  std::uint64_t csv_bytes = 0;
  std::size_t streams = 0;
  auto analyze_phase = [&]() -> std::optional<PhaseResult> {
    auto feed = offline::CaptureFeed::open(path);
    if (!feed) return error = feed.error().message, std::nullopt;
    offline::AnalyzeOptions options;
    options.pipeline = capture_pipeline(**feed, path);
    CountingBuf buf;
    std::ostream out(&buf);
    offline::Analyzer analyzer(options, out);
    const double c0 = cpu_seconds(), w0 = wall_seconds();
    auto summary = analyzer.run(**feed);
    PhaseResult r;
    r.cpu = cpu_seconds() - c0;
    r.wall = wall_seconds() - w0;
    if (!summary) return error = summary.error().message, std::nullopt;
    r.records = (*feed)->records();
    r.samples = summary->samples;
    r.segments = summary->segments;
    r.rows = summary->rows;
    r.bytes = (*feed)->size();
    csv_bytes = buf.bytes;
    streams = summary->streams.size();
    return r;
  };
  const std::pair<const char*, std::function<std::optional<PhaseResult>()>> phases[] = {
      {"read", read_phase}, {"decode", decode_phase}, {"analyze", analyze_phase}};
  for (const auto& [name, run] : phases) {
    std::vector<PhaseResult> runs;
    for (int i = 0; i < repeat; ++i) {
      auto r = run();
      if (!r) return fail(error);
      runs.push_back(*r);
    }
    std::sort(runs.begin(), runs.end(), [](const PhaseResult& a, const PhaseResult& b) { return a.cpu < b.cpu; });
    print_phase((std::string(name) + " median").c_str(), runs[runs.size() / 2]);
    if (repeat > 1) print_phase((std::string(name) + " best").c_str(), runs.front());
  }
  std::printf("csv bytes %" PRIu64 ", streams %zu, repeat %d\n", csv_bytes, streams, repeat);
  std::printf("VmHWM %ld kB  VmRSS %ld kB\n", status_kb("VmHWM:"), status_kb("VmRSS:"));

  if (dump_path.empty()) return 0;
  auto feed = offline::CaptureFeed::open(path);
  if (!feed) return fail(feed.error().message);
  DumpSink dump;
  dump.config = capture_pipeline(**feed, path);
  dump.limit = dump_segments;
  offline::SessionHost host(dump);
  offline::FeedRecord record;
  while (dump.segments.size() < dump.limit) {
    auto more = (*feed)->next(record);
    if (!more) return fail(more.error().message);
    if (!*more) break;
    if (auto applied = host.apply(record); !applied) return fail(applied.error().message);
  }

  // estimators: the six methods alone (no noise, no segmentation) on the dumped segments, repeated
  // until ≥ 0.5 s of CPU so the figure is not one cold pass.
  std::size_t longest = 0;
  std::uint64_t seg_samples = 0;
  for (const auto& s : dump.segments) {
    longest = std::max(longest, s.acc.size());
    seg_samples += s.acc.size();
  }
  core::EstimatorWorkspace ws(longest);
  double sink_value = 0.0;
  std::uint64_t passes = 0;
  const double c0 = cpu_seconds();
  double cpu = 0.0;
  do {
    for (const auto& s : dump.segments)
      for (core::Method m : core::kAllMethods)
        if (auto e = core::estimate(m, s.acc, s.params, ws)) sink_value += e->displacement.z();
    ++passes;
    cpu = cpu_seconds() - c0;
  } while (cpu < 0.5);
  std::printf("estimators (6 methods x 3 axes, %zu segments, %" PRIu64 " samples, %" PRIu64
              " passes): %.3f s cpu, %.2f M samples/cpu-s, %.2f us/segment [checksum %g]\n",
              dump.segments.size(), seg_samples, passes, cpu, 1e-6 * static_cast<double>(seg_samples * passes) / cpu,
              1e6 * cpu / static_cast<double>(dump.segments.size() * passes), sink_value);

  std::FILE* f = std::fopen(dump_path.c_str(), "wb");
  if (f == nullptr) return fail(dump_path + ": cannot write");
  // Layout (little-endian): "GSEG0001", uint32 count, then per segment uint32 n, uint32 rest,
  // float64 fs, fc, close, beta, 6×3 float64 displacements (cms lri lra msi ofi ddi), n×3 float64 acc.
  std::fwrite("GSEG0001", 1, 8, f);
  const auto count = static_cast<std::uint32_t>(dump.segments.size());
  std::fwrite(&count, sizeof count, 1, f);
  for (const auto& s : dump.segments) {
    const auto n = static_cast<std::uint32_t>(s.acc.size());
    const auto rest = static_cast<std::uint32_t>(s.params.rest_window);
    const double params[4] = {s.params.fs, s.params.ofi_fc, s.params.ofi_close, s.params.ofi_beta};
    std::fwrite(&n, sizeof n, 1, f);
    std::fwrite(&rest, sizeof rest, 1, f);
    std::fwrite(params, sizeof(double), 4, f);
    for (const auto& d : s.displacement) std::fwrite(d.data(), sizeof(double), 3, f);
    for (const auto& a : s.acc) std::fwrite(a.data(), sizeof(double), 3, f);
  }
  if (std::fclose(f) != 0) return fail(dump_path + ": write error");
  std::printf("dumped %u segments to %s\n", count, dump_path.c_str());
  return 0;
}
