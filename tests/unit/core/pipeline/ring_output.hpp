#pragma once
// The engine's output as the engine tests consume it: a bounded SPSC ring (the engine calls an
// EngineOutput from one thread at a time) read by a consumer thread of the test, as the daemon's
// server thread reads its hand-off. A full ring refuses, so the engine's drop count is exercised.
#include <atomic>
#include <boost/lockfree/spsc_queue.hpp>
#include <cstddef>
#include <cstdint>

#include "core/pipeline/engine.hpp"

namespace gaitd::test {

class RingOutput final : public core::EngineOutput {
 public:
  explicit RingOutput(std::size_t capacity) : ring_(capacity) {}
  bool publish(const core::PipelineEvent& event) override {
    // Flushed batches must not interleave: a second caller inside publish would be a second producer.
    if (inside_.exchange(true, std::memory_order_acq_rel)) overlaps_.fetch_add(1, std::memory_order_relaxed);
    const bool pushed = ring_.push(event);
    inside_.store(false, std::memory_order_release);
    if (!pushed) refused_.fetch_add(1, std::memory_order_relaxed);
    return pushed;
  }
  void flush() override { flushes_.fetch_add(1, std::memory_order_relaxed); }

  // Consumer side: one thread.
  bool pop(core::PipelineEvent& event) { return ring_.pop(event); }
  std::uint64_t flushes() const { return flushes_.load(std::memory_order_relaxed); }
  std::uint64_t refused() const { return refused_.load(std::memory_order_relaxed); }
  std::uint64_t overlaps() const { return overlaps_.load(std::memory_order_relaxed); }

 private:
  boost::lockfree::spsc_queue<core::PipelineEvent> ring_;
  std::atomic<bool> inside_{false};
  std::atomic<std::uint64_t> flushes_{0}, refused_{0}, overlaps_{0};
};

}  // namespace gaitd::test
