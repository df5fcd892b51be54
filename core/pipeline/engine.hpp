#pragma once
// The pipeline engine: runs every stream's StreamPipeline, fed by one bounded
// single-producer/single-consumer ring per stream (the stream's device thread is the producer),
// and hands each event to an EngineOutput as it is emitted, on the thread that runs the pipelines
// (the engine keeps no output queue of its own: the output's consumer has one, the daemon's server).
// The hot path takes no lock and allocates nothing; the pipeline thread sleeps on an atomic (futex)
// when there is no work, never spins. Adding/removing streams and changing SAMPLE output go through
// a small locked control queue that the pipeline thread looks at only when a flag says it is
// non-empty.
#include <array>
#include <atomic>
#include <boost/lockfree/spsc_queue.hpp>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "core/pipeline/stream_pipeline.hpp"

namespace gaitd::core {

struct EngineCounters {
  std::uint64_t items = 0;           // items processed
  std::uint64_t events = 0;          // events the output took
  std::uint64_t dropped_events = 0;  // events the output refused (its hand-off full) or no output was set: counted
  std::uint64_t wakeups = 0;
};

class PipelineEngine;

// Where the engine publishes (the daemon: DaemonBackend, which encodes the protocol objects into the
// server's hand-off). Called by whichever thread runs the pipelines — a device thread in producer
// drain or the pipeline thread — exactly one at a time, each caller's calls ordered after the
// previous one's (the engine's hand-over of draining_), so an implementation sees one producer and
// the events of a stream in their order. Neither call may block.
class EngineOutput {
 public:
  virtual ~EngineOutput() = default;
  // Every event, as the pipeline emits it. False when it was dropped (a hand-off full): the engine
  // counts it in dropped_events, the output may count it too.
  virtual bool publish(const PipelineEvent& event) = 0;
  // Once after each batch that published something: the consumer's wake-up, coalesced.
  virtual void flush() = 0;
};

// Producer handle of one stream. Used by exactly one thread (the stream's device thread).
class StreamInput {
 public:
  StreamId id() const { return id_; }
  // Non-blocking. False when the ring is full: the item is dropped and counted.
  bool push_sample(const RawSample& sample);
  bool push_command(const StreamCommand& command);
  // Replay of a capture: the stream resumes from `seed` at this point of its items
  // (StreamPipeline::seed). False while a previous seed waits to be applied, or when the ring is full.
  bool push_seed(const StreamSeed& seed);
  std::uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  // StreamPipeline::closing_soon() as of the last batch processed; true until the first. A hint
  // for the producer's read pacing (DeviceLink), so relaxed.
  bool closing_soon() const { return closing_soon_.load(std::memory_order_relaxed); }

 private:
  friend class PipelineEngine;
  StreamInput(PipelineEngine& engine, StreamId id, std::size_t capacity) : engine_(engine), id_(id), ring_(capacity) {}
  bool push(const StreamItem& item);
  PipelineEngine& engine_;
  StreamId id_;
  boost::lockfree::spsc_queue<StreamItem> ring_;
  std::atomic<std::uint64_t> dropped_{0};
  std::atomic<bool> closing_soon_{true};
  StreamSeed seed_;  // written by the producer before its kSeed item, read by the consumer after it
  std::atomic<bool> seed_pending_{false};
};

class PipelineEngine {
 public:
  struct Options {
    std::size_t ring_capacity = 8192;  // items per stream (16 s at 512 Hz)
    // Must outlive the engine's stop(). Null: every event is dropped and counted.
    EngineOutput* output = nullptr;
    // Set on every stream's pipeline (StreamPipeline::set_segment_observer), e.g. to build SEGMENT
    // profiles. Runs on the pipeline thread.
    std::function<void(StreamId, const SegmentResult&, std::span<const Vec3>, const EstimatorParams&)> segment_observer;
    // While the engine runs, a producer whose push finds nobody processing runs the pipelines
    // itself (it becomes, for that batch, the rings' one consumer and the output's one caller)
    // instead of waking the pipeline thread. Measured with 3 devices at 512 Hz
    // (docs/PERFORMANCE.md "Daemon"): the pipeline thread's ≈ 1 500 futex wake-ups a second were
    // ≈ a third of gaitd's CPU and one cross-CPU hand-off of every DISTANCE's latency. The thread
    // remains for control changes and the final drain. Off: every item goes through the thread.
    bool producer_drain = true;
  };
  PipelineEngine(PipelineConfig config, Options options);
  explicit PipelineEngine(PipelineConfig config) : PipelineEngine(std::move(config), Options()) {}
  ~PipelineEngine();
  PipelineEngine(const PipelineEngine&) = delete;
  PipelineEngine& operator=(const PipelineEngine&) = delete;

  void start();
  void stop();  // drains what is queued, then joins

  // Thread-safe. The returned handle stays valid until remove_stream (or the engine dies).
  Expected<StreamInput*> add_stream(const StreamInfo& info);
  void remove_stream(StreamId id);
  void set_sample_decimation(StreamId id, std::uint32_t decimation);

  EngineCounters counters() const;
  StreamCounters stream_counters(StreamId id) const;

 private:
  friend class StreamInput;
  struct Slot;
  struct Control;
  void run();
  void apply_controls();
  void wake();
  void pushed();
  void drain_here();
  bool drain_once();

  static constexpr std::size_t kMaxStreams = 256;
  PipelineConfig config_;
  Options options_;
  std::array<std::atomic<Slot*>, kMaxStreams> slots_{};  // by StreamId; owned via owned_
  std::vector<std::unique_ptr<Slot>> owned_;             // guarded by control_mutex_
  std::vector<Slot*> active_;                            // pipeline thread only
  StreamId next_id_ = 0;                                 // guarded by control_mutex_

  std::mutex control_mutex_;
  std::vector<Control> controls_;
  std::atomic<bool> control_pending_{false};

  // Who processes: exactly one thread at a time holds draining_ (the pipeline thread or a producer
  // in drain_here); pending_ counts items pushed and not yet processed (it may dip below zero for a
  // moment: a drainer can pop an item before its producer counted it).
  std::atomic<bool> draining_{false};
  std::atomic<bool> producer_drain_{false};  // Options::producer_drain, while started and not stopping
  std::atomic<std::int64_t> pending_{0};
  std::atomic<std::uint32_t> work_seq_{0};
  std::atomic<std::uint32_t> sleeping_{0};  // 1 while run() may wait (wake())
  std::atomic<bool> stop_{false};
  std::thread thread_;

  std::atomic<std::uint64_t> items_{0}, events_{0}, dropped_events_{0}, wakeups_{0};
};

}  // namespace gaitd::core
