#include <gtest/gtest.h>
#include <thread>

#include "core/pipeline/engine.hpp"
#include "tests/unit/core/pipeline/pipeline_fixture.hpp"
#include "tests/unit/core/pipeline/ring_output.hpp"

using namespace gaitd;
using namespace gaitd::core;

TEST(PipelineEngine, ThreeProducerThreadsEveryEventArrivesInStreamOrder) {
  auto profile = *sim::sensor_profile("ls");
  test::RingOutput output(1 << 14);
  PipelineEngine engine(PipelineConfig{}, PipelineEngine::Options{1 << 14, &output, {}});
  engine.start();
  std::vector<StreamInput*> inputs;
  std::vector<std::vector<RawSample>> data;
  for (int i = 0; i < 3; ++i) {
    auto input = engine.add_stream(test::ln_stream_info(profile, "dev" + std::to_string(i) + "/accel_ln"));
    ASSERT_TRUE(input);
    inputs.push_back(*input);
    data.push_back(test::simulate_ln("paper:exp4", "ls", 7.0, 100 + i));
  }
  std::vector<PipelineEvent> events;
  std::atomic<bool> done{false};
  std::thread consumer([&] {
    PipelineEvent e;
    while (!done.load()) {
      while (output.pop(e)) events.push_back(e);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    while (output.pop(e)) events.push_back(e);
  });
  std::vector<std::thread> producers;
  for (int i = 0; i < 3; ++i)
    producers.emplace_back([&, i] {
      for (const auto& s : data[i]) {
        while (!inputs[i]->push_sample(s)) std::this_thread::yield();  // the test waits; the daemon drops
      }
    });
  for (auto& p : producers) p.join();
  engine.stop();
  done.store(true);
  consumer.join();

  std::array<std::uint32_t, 3> last_segment{};
  std::array<int, 3> distances{};
  for (const auto& e : events) {
    if (const auto* r = std::get_if<SegmentResult>(&e)) {
      ASSERT_LT(r->stream, 3);
      EXPECT_GT(r->segment, last_segment[r->stream]) << "segments of a stream arrive in order";
      last_segment[r->stream] = r->segment;
      ++distances[r->stream];
    }
  }
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(distances[i], 2) << "stream " << i;
    EXPECT_EQ(engine.stream_counters(static_cast<StreamId>(i)).samples, data[i].size());
  }
  EXPECT_EQ(engine.counters().dropped_events, 0u);
  EXPECT_EQ(engine.counters().events, events.size()) << "every event the output took is counted";
  EXPECT_GT(output.flushes(), 0u);
  EXPECT_LE(output.flushes(), engine.counters().events) << "at most one flush per batch that published";
  EXPECT_EQ(output.overlaps(), 0u) << "the output is called from one thread at a time";
}

TEST(PipelineEngine, OutputThatRefusesIsCountedNeverWaitedFor) {
  // An output whose hand-off is full (nobody pops) refuses: the engine goes on and counts every
  // refused event in dropped_events (STATS dropped_results).
  auto profile = *sim::sensor_profile("ls");
  test::RingOutput output(2);
  PipelineEngine engine(PipelineConfig{}, PipelineEngine::Options{1 << 14, &output, {}});
  engine.start();
  StreamInput* input = *engine.add_stream(test::ln_stream_info(profile, "d/accel_ln"));
  const auto data = test::simulate_ln("paper:exp4", "ls", 7.0, 100);
  for (const auto& s : data)
    while (!input->push_sample(s)) std::this_thread::yield();
  engine.stop();
  const EngineCounters c = engine.counters();
  EXPECT_EQ(engine.stream_counters(input->id()).samples, data.size());
  EXPECT_GE(c.events, 1u);
  EXPECT_LE(c.events, 2u) << "nobody popped a ring of two";
  EXPECT_GT(c.dropped_events, 0u);
  EXPECT_EQ(c.dropped_events, output.refused());
}

TEST(PipelineEngine, FullRingDropsAndCountsInsteadOfBlocking) {
  auto profile = *sim::sensor_profile("ls");
  PipelineEngine engine(PipelineConfig{}, PipelineEngine::Options{64, nullptr, {}});
  auto input = *engine.add_stream(test::ln_stream_info(profile, "d/accel_ln"));  // engine not started
  RawSample s;
  s.flags = kAccInCounts;
  s.acc = Vec3(2047, 2047, 2047 + 83 * 9.8);
  std::size_t accepted = 0;
  for (int i = 0; i < 1000; ++i) accepted += input->push_sample(s) ? 1 : 0;
  EXPECT_LE(accepted, 64u);
  EXPECT_EQ(input->dropped(), 1000 - accepted);
}

TEST(PipelineEngine, IdleEngineSleeps) {
  PipelineEngine engine(PipelineConfig{});
  engine.start();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  // A spinning thread would wake thousands of times; a sleeping one not at all.
  EXPECT_LE(engine.counters().wakeups, 2u);
  engine.stop();
}
