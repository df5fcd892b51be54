// The engine's whole per-sample path — producer push into the stream's SPSC ring, the drain and
// stage chain, the EngineOutput call (here a ring), the consumer's pop — allocates nothing in steady
// state (issue: "no heap allocation per sample"). A counting operator new sees every thread.
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <gtest/gtest.h>
#include <new>
#include <thread>

#include "core/pipeline/engine.hpp"
#include "tests/support/counting_new.hpp"
#include "tests/unit/core/pipeline/pipeline_fixture.hpp"
#include "tests/unit/core/pipeline/ring_output.hpp"

using namespace gaitd;
using namespace gaitd::core;

namespace {

// Pushes `samples`, draining the output as it goes into `out` (reserved beforehand), until the
// engine has consumed every sample.
std::size_t run_period(PipelineEngine& engine, test::RingOutput& output, StreamInput& input,
                       const std::vector<RawSample>& samples, std::size_t begin, std::size_t end,
                       std::vector<SegmentResult>& out) {
  PipelineEvent event;
  std::size_t events = 0;
  const auto drain = [&] {
    while (output.pop(event)) {
      ++events;
      if (const auto* r = std::get_if<SegmentResult>(&event)) out.push_back(*r);
    }
  };
  for (std::size_t i = begin; i < end; ++i) {
    while (!input.push_sample(samples[i])) {
      drain();
      std::this_thread::yield();
    }
    if ((i & 63) == 0) drain();
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (engine.stream_counters(input.id()).samples < end && std::chrono::steady_clock::now() < deadline) {
    drain();
    std::this_thread::yield();
  }
  drain();
  return events;
}

}  // namespace

TEST(PipelineEngine, NoHeapAllocationPerSampleFromRingToConsumer) {
  auto profile = *sim::sensor_profile("ls:noise");
  // One period of the experiment, then the very same period twice more (device time and counter
  // continued): "steady state" means the caches are warm — the noise weights of each segment length
  // (a segment of a length never seen before fills one cache entry: a per-segment cost, bounded by
  // the cache size) and the OFI cut-off.
  // 6 s: the 2.5 s lead rest, the 1.7 s stroke and 1.8 s of its rest, so the copies join at rest.
  std::vector<RawSample> samples = test::simulate_ln("paper:exp2", "ls:noise", 6.0, 17);
  const std::size_t n = samples.size();
  const double period = static_cast<double>(n) / profile.info.rate_hz;
  for (int k = 1; k <= 2; ++k)
    for (std::size_t i = 0; i < n; ++i) {
      RawSample s = samples[i];
      s.t += k * period;
      s.counter += k * n;
      samples.push_back(s);
    }
  const std::size_t half = 2 * n;  // periods 1 and 2 warm up (the first starts with calibration)
  test::RingOutput output(1 << 14);
  PipelineEngine engine(PipelineConfig{}, PipelineEngine::Options{1 << 12, &output, {}});
  auto input = engine.add_stream(test::ln_stream_info(profile, "d/accel_ln"));
  ASSERT_TRUE(input);
  engine.start();
  std::vector<SegmentResult> results;
  results.reserve(1024);
  run_period(engine, output, **input, samples, 0, half, results);
  const std::size_t segments_before = results.size();
  const auto before = test::allocation_count();
  const std::size_t events = run_period(engine, output, **input, samples, half, samples.size(), results);
  const auto after = test::allocation_count();
  engine.stop();
  ASSERT_EQ(engine.stream_counters((*input)->id()).samples, samples.size()) << "the engine did not finish";
  EXPECT_EQ(results.size(), 3u) << "one segment per period";
  EXPECT_GT(results.size(), segments_before) << "the measured period must close a segment too";
  EXPECT_GT(events, results.size() - segments_before);
  EXPECT_EQ(after - before, 0u) << "allocations while " << samples.size() - half << " samples went through";
}
