// With producer_drain a producer that finds the engine idle processes the items itself, so a sample
// costs no wake-up of the pipeline thread (docs/PERFORMANCE.md "Daemon"). It must give the same
// events as the pipeline thread would, in stream order, never leave an item behind when several
// producers race for the hand-over, and never lose an item pushed before stop().
#include <atomic>
#include <gtest/gtest.h>
#include <thread>

#include "core/pipeline/engine.hpp"
#include "tests/unit/core/pipeline/pipeline_fixture.hpp"
#include "tests/unit/core/pipeline/ring_output.hpp"

namespace gaitd::core {
namespace {

const std::array<std::string, 3> kNames = {"dev0/accel_ln", "dev1/accel_ln", "dev2/accel_ln"};

struct DrainRun {
  std::vector<std::vector<std::pair<std::uint32_t, double>>> distances;  // per stream: (segment, msi)
  std::vector<std::uint64_t> samples;
  EngineCounters counters;
};

// Three producer threads push three simulated streams as fast as the rings take them while a
// consumer thread pops the output, as the daemon's server thread does its hand-off.
DrainRun run_three_streams(bool producer_drain) {
  auto profile = *sim::sensor_profile("ls");
  PipelineEngine::Options options;
  options.ring_capacity = 1 << 12;
  test::RingOutput output(1 << 14);
  options.output = &output;
  options.producer_drain = producer_drain;
  PipelineEngine engine(PipelineConfig{}, options);
  engine.start();
  std::vector<StreamInput*> inputs;
  std::vector<std::vector<RawSample>> data;
  for (int i = 0; i < 3; ++i) {
    auto input = engine.add_stream(test::ln_stream_info(profile, kNames[i]));
    EXPECT_TRUE(input);
    inputs.push_back(*input);
    data.push_back(test::simulate_ln("paper:exp4", "ls", 7.0, 100 + i));
  }
  DrainRun run;
  run.distances.resize(3);
  std::atomic<bool> done{false};
  std::thread consumer([&] {
    PipelineEvent e;
    auto take = [&] {
      while (output.pop(e))
        if (const auto* r = std::get_if<SegmentResult>(&e))
          run.distances[r->stream].emplace_back(r->segment,
                                                r->estimates[static_cast<std::size_t>(Method::kMsi)].distance);
    };
    while (!done.load()) {
      take();
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    take();
  });
  std::vector<std::thread> producers;
  for (int i = 0; i < 3; ++i)
    producers.emplace_back([&, i] {
      for (const auto& s : data[i])
        while (!inputs[i]->push_sample(s)) std::this_thread::yield();  // the test waits; the daemon drops
    });
  for (auto& p : producers) p.join();
  engine.stop();
  done.store(true);
  consumer.join();
  for (int i = 0; i < 3; ++i) {
    run.samples.push_back(engine.stream_counters(static_cast<StreamId>(i)).samples);
    EXPECT_EQ(run.samples.back(), data[i].size()) << "stream " << i << ": every pushed sample processed";
  }
  run.counters = engine.counters();
  EXPECT_EQ(output.overlaps(), 0u) << "the output is called from one thread at a time";
  return run;
}

TEST(EngineProducerDrain, SameEventsAsThePipelineThreadWithoutWakingIt) {
  const DrainRun drained = run_three_streams(true);
  const DrainRun threaded = run_three_streams(false);
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(drained.distances[i].size(), 2u) << "stream " << i;
    EXPECT_LT(drained.distances[i][0].first, drained.distances[i][1].first) << "segments in order";
    EXPECT_EQ(drained.distances[i], threaded.distances[i]) << "stream " << i << ": bit-identical results";
  }
  EXPECT_EQ(drained.counters.items, threaded.counters.items);
  EXPECT_EQ(drained.counters.dropped_events, 0u);
  // The pipeline thread wakes for the three add_stream controls and stop(), not per sample (of thousands
  // of items); a few spurious wake-ups of the condition variable are allowed (9 seen under TSan on a
  // loaded machine).
  EXPECT_LE(drained.counters.wakeups, 16u) << "of " << drained.counters.items << " items";
}

TEST(EngineProducerDrain, StopRacingProducersLosesNothingPushedBeforeIt) {
  // stop() while three producers push (each a bounded burst, as device threads that stop right
  // after): whatever a producer is draining at that moment is handed over to the final drain, and
  // every sample accepted before stop() was called is processed.
  auto profile = *sim::sensor_profile("ls");
  PipelineEngine engine(PipelineConfig{});
  engine.start();
  std::vector<StreamInput*> inputs;
  for (int i = 0; i < 3; ++i) inputs.push_back(*engine.add_stream(test::ln_stream_info(profile, kNames[i])));
  const auto data = test::simulate_ln("static", "ls", 4.0, 7);
  std::array<std::atomic<std::uint64_t>, 3> accepted{};
  std::atomic<int> started{0};
  std::vector<std::thread> producers;
  for (int i = 0; i < 3; ++i)
    producers.emplace_back([&, i] {
      started.fetch_add(1);
      for (int round = 0; round < 4; ++round)
        for (const auto& s : data)
          if (inputs[i]->push_sample(s)) accepted[i].fetch_add(1);
    });
  while (started.load() < 3 || accepted[0].load() < 500) std::this_thread::yield();
  std::array<std::uint64_t, 3> before_stop{};
  for (int i = 0; i < 3; ++i) before_stop[i] = accepted[i].load();
  engine.stop();
  for (auto& p : producers) p.join();
  for (int i = 0; i < 3; ++i) {
    const auto processed = engine.stream_counters(static_cast<StreamId>(i)).samples;
    EXPECT_GE(processed, before_stop[i]) << "stream " << i;
    EXPECT_LE(processed, accepted[i].load()) << "stream " << i;
  }
}

}  // namespace
}  // namespace gaitd::core
