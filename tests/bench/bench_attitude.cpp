// The cost of the attitude path (docs/PERFORMANCE.md, "Attitude path"; issue 12 item 8), on the
// project's simulator with an MTi-class IMU (accelerometer, gyro, magnetometer), through the real
// StreamPipeline:
//   - per sample: a whole stream through process_sample(), the gyro path (attitude.source = "auto")
//     against the accelerometer-only path ("accelerometer") on the very same samples, in motion mode
//     (robot strokes, still and rotating) and in gait mode (a foot-mounted walk);
//   - per segment close: the CPU time of the one process_sample() call that closes a segment (what a
//     DISTANCE waits for: on the gyro path reconstruct_segment, the estimates and the noise with its
//     attitude terms; the weights were prepared before the close, as in the daemon), for segments of
//     N ≈ 200, 680, 1600 and 3200 samples, both paths;
//   - reconstruct_segment() alone on the same N, and propagate() alone (one gyro step).
// Compare the two paths as ratios within one run; under load, count instructions with callgrind
// (the command is in docs/PERFORMANCE.md).
#include <benchmark/benchmark.h>

#include <cmath>
#include <ctime>
#include <numbers>
#include <string>
#include <vector>

#include "core/attitude/attitude.hpp"
#include "core/attitude/segment_attitude.hpp"
#include "core/pipeline/stream_pipeline.hpp"
#include "core/sim/sensor_model.hpp"
#include "tests/unit/core/pipeline/pipeline_fixture.hpp"

namespace {

using namespace gaitd::core;

using Stream = gaitd::test::ImuStream;

// `seconds` of `spec` (repeated) from an `mti`-profile IMU at fs, mounted at an angle on its body.
Stream simulate(const std::string& spec, double fs, double seconds) {
  auto scenario = *sim::Scenario::parse(spec, 1);
  scenario.repeat();
  return gaitd::test::simulate_imu(scenario, fs, 1, seconds);
}

struct CountSegments final : EventSink {
  std::size_t segments = 0, samples = 0;
  std::size_t tracked = 0;  // segments whose attitude the gyro followed
  void emit(const PipelineEvent& e) override {
    if (const auto* r = std::get_if<SegmentResult>(&e)) {
      ++segments;
      samples += r->samples;
      tracked += r->attitude_tracked ? 1 : 0;
    }
  }
};

PipelineConfig config_for(bool gait, bool gyro) {
  PipelineConfig config;
  config.attitude.source = gyro ? AttitudeSource::kAuto : AttitudeSource::kAccelerometer;
  if (gait) {
    // As `gaitd --simulate=walk` runs the walker's feet (daemon/gaitd/daemon_backend.cpp).
    config.segmentation.mode = SegmentationMode::kGait;
    config.axis = Axis::kTravel;
  }
  return config;
}

double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// The streams: 0 = robot strokes that do not rotate (both paths see the same segments), 1 = strokes
// that pitch, roll, tilt and turn (the accelerometer-only path cannot find their rests: it sees one
// too_long segment after another), 2 = a foot-mounted walk (gait mode).
constexpr const char* kStreamNames[] = {"strokes", "rotating strokes", "foot walk"};
const Stream& stream_for(int which) {
  static const Stream strokes = simulate("strokes", 400.0, 60.0);
  static const Stream rotating = simulate("strokes:rotate:tilt:turn", 400.0, 60.0);
  static const Stream walk = simulate("walk", 400.0, 60.0);
  return which == 0 ? strokes : which == 1 ? rotating : walk;
}

// Per sample: 60 s of a stream at 400 Hz through a fresh pipeline (created outside the timing),
// closes included. Arguments: the stream (above), gyro (0 = attitude.source "accelerometer",
// 1 = "auto").
void BM_PipelinePerSample(benchmark::State& state) {
  const bool gait = state.range(0) == 2, gyro = state.range(1) != 0;
  const Stream& stream = stream_for(static_cast<int>(state.range(0)));
  const PipelineConfig config = config_for(gait, gyro);
  CountSegments sink;
  for (auto _ : state) {
    state.PauseTiming();
    auto pipeline = std::move(StreamPipeline::create(0, stream.info, config).value());
    sink = CountSegments{};
    state.ResumeTiming();
    for (const RawSample& s : stream.samples) pipeline->process_sample(s, sink);
    benchmark::DoNotOptimize(sink.segments);
    state.PauseTiming();
    if (pipeline->attitude_tracked() != gyro || sink.segments == 0)
      state.SkipWithError("the stream did not take the path asked for, or closed no segment");
    pipeline.reset();
    state.ResumeTiming();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(stream.samples.size()));
  state.counters["segments"] = static_cast<double>(sink.segments);
  state.counters["mean_N"] = sink.segments ? static_cast<double>(sink.samples) / static_cast<double>(sink.segments) : 0;
  state.SetLabel(std::string(gait ? "gait, " : "motion, ") + kStreamNames[state.range(0)] +
                 (gyro ? ", gyro path" : ", accelerometer only"));
}
BENCHMARK(BM_PipelinePerSample)->ArgsProduct({{0, 1, 2}, {0, 1}})->Unit(benchmark::kMillisecond);

// One close per iteration: feeds the stream (over and over, a fresh pipeline each pass) until a
// process_sample() call closes a segment, and reports that call's CPU time (the thread's CPU clock)
// as the iteration's manual time. The first close of a pass is left out: on a stream's first
// segment the pipeline also searches OFI's cut-off, once per stream.
void time_closes(benchmark::State& state, const Stream& stream, const PipelineConfig& config, bool gyro,
                 bool compute_ahead = true) {
  std::unique_ptr<StreamPipeline> pipeline;
  std::size_t next = stream.samples.size();
  CountSegments sink;
  std::size_t closes = 0, samples = 0;
  for (auto _ : state) {
    double timed = -1.0;
    std::size_t passes = 0;
    while (timed < 0.0) {
      if (next == stream.samples.size()) {
        if (++passes > 2) {
          state.SkipWithError("a pass of the stream closed no second segment");
          return;
        }
        pipeline = std::move(StreamPipeline::create(0, stream.info, config).value());
        pipeline->set_compute_ahead(compute_ahead);
        sink = CountSegments{};
        next = 0;
      }
      const std::size_t before = sink.segments, before_samples = sink.samples;
      const double t0 = thread_cpu_s();
      pipeline->process_sample(stream.samples[next++], sink);
      const double t1 = thread_cpu_s();
      if (sink.segments != before && sink.segments > 1) {
        timed = t1 - t0;
        ++closes;
        samples += sink.samples - before_samples;
      }
    }
    if (gyro ? sink.tracked == 0 : sink.tracked != 0) {
      state.SkipWithError("a segment did not take the path asked for");
      return;
    }
    state.SetIterationTime(timed);
  }
  state.counters["mean_N"] = closes ? static_cast<double>(samples) / static_cast<double>(closes) : 0.0;
}

// Strokes whose segments come out N samples long at 512 Hz: motion time ≈ N/fs minus the margins the
// detector adds (tuned once; the N measured is reported as mean_N), and a length that keeps the peak
// acceleration near the default stroke's 0.9 m/s² ((10/√3)·length/time², docs/SIMULATOR.md), so that
// the detector sees every stroke alike.
struct CloseCase {
  int n;
  double time_s, length_m;
};
constexpr double kCloseFs = 512.0;
constexpr CloseCase kCloseCases[] = {{200, 0.28, 0.012}, {680, 1.22, 0.23}, {1600, 3.08, 1.5}, {3200, 6.12, 5.0}};

// Per close, motion mode. Arguments: the case (N), the path: 0 = accelerometer only and 1 = gyro
// on the same strokes that do not rotate, 2 = gyro on strokes that pitch or roll and turn by 90°.
void BM_SegmentClose(benchmark::State& state) {
  const CloseCase& c = kCloseCases[state.range(0)];
  const int path = static_cast<int>(state.range(1));
  const std::string spec = std::string(path == 2 ? "strokes:rotate:turn" : "strokes") +
                           ":count=8:rest=1.5:time=" + std::to_string(c.time_s) +
                           ":length=" + std::to_string(c.length_m);
  const Stream stream = simulate(spec, kCloseFs, 8 * (c.time_s + 1.5) + 2.5 + 1.0);
  time_closes(state, stream, config_for(false, path != 0), path != 0);
  state.SetLabel(std::string("N ~ ") + std::to_string(c.n) +
                 (path == 0 ? ", accelerometer only" : path == 1 ? ", gyro path" : ", gyro path, rotating"));
}
BENCHMARK(BM_SegmentClose)
    ->ArgsProduct({{0, 1, 2, 3}, {0, 1, 2}})
    ->UseManualTime()
    ->Unit(benchmark::kMicrosecond);

// A gait-mode close, at the walk's own stride length (≈ 1 s at 200 Hz, the daemon's simulated MTi).
// Arguments: the path (0 = accelerometer only, 1 = gyro), and whether the stride is computed ahead of
// its closing sample (1, the default) or on it (0).
void BM_StrideClose(benchmark::State& state) {
  const bool gyro = state.range(0) != 0, ahead = state.range(1) != 0;
  static const Stream stream = simulate("walk", 200.0, 60.0);
  time_closes(state, stream, config_for(true, gyro), gyro, ahead);
  state.SetLabel(std::string(gyro ? "gait, gyro path" : "gait, accelerometer only") +
                 (ahead ? ", computed ahead" : ", computed on the closing sample"));
}
BENCHMARK(BM_StrideClose)->ArgsProduct({{0, 1}, {0, 1}})->UseManualTime()->Unit(benchmark::kMicrosecond);

// reconstruct_segment() alone: N samples of a segment that pitches by up to 30° and back while it
// turns by 90°, with 0.5 s of rest context either side (256 samples at 512 Hz).
void BM_ReconstructSegment(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const std::size_t before = 256, after = 256, total = before + n + after;
  const double h = 1.0 / kCloseFs, g = kStandardGravity;
  std::vector<double> t(total);
  std::vector<Vec3> f(total), w(total), m(total), acc(n);
  std::vector<std::uint8_t> bits(total, kSegmentGyro | kSegmentMag);
  std::vector<Quat> q(n + after);
  const Vec3 earth_field(0.2, 0.0, -0.4);
  Quat attitude = Quat::Identity();
  for (std::size_t k = 0; k < total; ++k) {
    t[k] = static_cast<double>(k) * h;
    const double u = k < before || k >= before + n ? 0.0 : static_cast<double>(k - before) / static_cast<double>(n);
    // Body rates: pitch out and back (a full sine period), yaw by 90° over the segment.
    const double pitch_rate = (30.0 * std::numbers::pi / 180.0) * std::numbers::pi * std::sin(2 * std::numbers::pi * u) /
                              (static_cast<double>(n) * h),
                 yaw_rate = u > 0.0 ? (std::numbers::pi / 2.0) / (static_cast<double>(n) * h) : 0.0;
    w[k] = Vec3(0.0, pitch_rate, yaw_rate) + Vec3(0.001, -0.002, 0.0015);
    if (k > 0) attitude = propagate(attitude, w[k - 1], w[k], Vec3(0.001, -0.002, 0.0015), h);
    const Vec3 a_global(0.3 * std::sin(2 * std::numbers::pi * u), 0.0, 0.0);
    f[k] = attitude.conjugate() * (a_global + Vec3(0.0, 0.0, g));
    m[k] = attitude.conjugate() * earth_field;
  }
  SegmentSamples in;
  in.t = t;
  in.f = f;
  in.w = w;
  in.m = m;
  in.bits = bits;
  in.before = before;
  in.samples = n;
  in.after = after;
  in.rest_window = 26;
  SegmentAttitudeInputs inputs;
  inputs.bias = Vec3(0.001, -0.002, 0.0015);
  inputs.bias_min_rotation = 20.0 * std::numbers::pi / 180.0;
  inputs.magnetic = magnetic_reference(m[0], f[0]);
  for (auto _ : state) {
    auto r = reconstruct_segment(in, inputs, acc, q);
    if (!r) state.SkipWithError(r.error().message.c_str());
    benchmark::DoNotOptimize(r);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(total));
}
BENCHMARK(BM_ReconstructSegment)->Arg(200)->Arg(680)->Arg(1600)->Arg(3200)->Unit(benchmark::kMicrosecond);

// propagate() alone: one trapezoid step of the attitude (rotation_exp, the product, the renormalisation),
// over 1024 distinct rates so that nothing is hoisted.
void BM_Propagate(benchmark::State& state) {
  std::vector<Vec3> rates(1024);
  for (std::size_t k = 0; k < rates.size(); ++k) {
    const double x = static_cast<double>(k);
    rates[k] = Vec3(std::sin(0.01 * x), std::cos(0.013 * x), 0.5 * std::sin(0.007 * x));
  }
  const Vec3 bias(0.001, -0.002, 0.0015);
  Quat q = Quat::Identity();
  std::size_t k = 1;
  for (auto _ : state) {
    q = propagate(q, rates[k - 1], rates[k], bias, 1.0 / 400.0);
    benchmark::DoNotOptimize(q);
    if (++k == rates.size()) k = 1;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Propagate);

}  // namespace
