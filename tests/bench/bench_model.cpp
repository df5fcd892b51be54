// Throughput of the simulator, the orientation calibration and the segmenter
// (docs/PERFORMANCE.md, "Simulator, calibration, segmentation"): samples/s per profile through
// SensorSimulator::next() (the emulators' per-sample cost), calibrate_orientation on a 1 s window,
// and Segmenter::push() in each mode on the real chain's samples (the pipeline's per-sample cost).
#include <benchmark/benchmark.h>
#include <string>
#include <vector>

#include "core/calibration/orientation.hpp"
#include "core/segment/segmenter.hpp"
#include "core/sim/sensor_model.hpp"
#include "tests/unit/core/segment/chain.hpp"

namespace {

using namespace gaitd::core;

const char* const kProfiles[] = {"xs", "ls", "wr"};

void BM_SimulatorNext(benchmark::State& state) {
  const std::string id = kProfiles[state.range(0)];
  sim::SensorSimulator simulator(*sim::sensor_profile(id), sim::Scenario::parse("paper")->repeat(), Mat3::Identity(), 1,
                                 gaitd::test::device_format(id));
  for (auto _ : state) {
    sim::SimulatedSample s = simulator.next();
    benchmark::DoNotOptimize(s);
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(id);
}
BENCHMARK(BM_SimulatorNext)->DenseRange(0, 2);

void BM_CalibrateOrientation(benchmark::State& state) {
  sim::SensorSimulator simulator(*sim::sensor_profile("ls"), *sim::Scenario::parse("static"), Mat3::Identity(), 1);
  std::vector<CalibratedSample> window(512);
  for (auto& c : window) {
    const sim::SimulatedSample s = simulator.next();
    c.t = s.t;
    c.acc = s.quantised;
    c.mag = s.mag;
    c.flags = kMagValid;
  }
  for (auto _ : state) {
    auto r = calibrate_orientation(window, 1.0);
    benchmark::DoNotOptimize(r);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(window.size()));
}
BENCHMARK(BM_CalibrateOrientation);

void BM_SegmenterPush(benchmark::State& state) {
  gaitd::test::ChainOptions opt;
  opt.profile = "ls";
  opt.scenario = "paper";
  static const gaitd::test::Chain chain = gaitd::test::run_chain(opt);
  SegmentationConfig config;
  config.mode = static_cast<SegmentationMode>(state.range(0));
  Segmenter seg(config, std::nullopt, chain.fs, chain.sigma);
  std::size_t k = 0, closed = 0;
  for (auto _ : state) {
    if (seg.push(chain.samples[k]) == SegmentEvent::kClosed) ++closed;
    if (++k == chain.samples.size()) k = 0;
    if (config.mode == SegmentationMode::kMarks && k % 1024 == 0) seg.mark(chain.samples[k].t);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["segments"] = static_cast<double>(closed);
  state.SetLabel(config.mode == SegmentationMode::kMotion  ? "motion"
                 : config.mode == SegmentationMode::kFixed ? "fixed"
                                                           : "marks");
}
BENCHMARK(BM_SegmenterPush)->DenseRange(0, 2);

}  // namespace
