#include <gtest/gtest.h>

#include <thread>

#include "core/pipeline/engine.hpp"
#include "tests/unit/core/pipeline/pipeline_fixture.hpp"

using namespace gaitd;
using namespace gaitd::core;

TEST(PipelineEngine, ThreeProducerThreadsEveryEventArrivesInStreamOrder) {
  auto profile = *sim::sensor_profile("ls");
  PipelineEngine engine(PipelineConfig{}, PipelineEngine::Options{1 << 14, 1 << 14});
  std::atomic<int> wakes{0};
  engine.set_output_callback([&] { wakes.fetch_add(1); });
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
      while (engine.pop(e)) events.push_back(e);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    while (engine.pop(e)) events.push_back(e);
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
  EXPECT_GT(wakes.load(), 0);
}

TEST(PipelineEngine, FullRingDropsAndCountsInsteadOfBlocking) {
  auto profile = *sim::sensor_profile("ls");
  PipelineEngine engine(PipelineConfig{}, PipelineEngine::Options{64, 64});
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
