#include "core/pipeline/engine.hpp"

namespace gaitd::core {

struct PipelineEngine::Slot {
  std::unique_ptr<StreamInput> input;
  std::unique_ptr<StreamPipeline> pipeline;
  // Mirrors of the pipeline's counters, refreshed after each batch, readable from any thread.
  std::atomic<std::uint64_t> samples{0}, rejected{0}, lost{0}, segments{0}, discarded{0}, calibrations{0}, refusals{0};
  bool removed = false;  // pipeline thread only
};

struct PipelineEngine::Control {
  enum class Kind : std::uint8_t { kAdd, kRemove, kDecimation } kind = Kind::kAdd;
  StreamId id = 0;
  std::uint32_t decimation = 0;
};

namespace {
// Hands each event to the output as the pipeline emits it; a refusal is counted (STATS shows it;
// never silent).
class OutputSink final : public EventSink {
 public:
  OutputSink(EngineOutput* output, std::atomic<std::uint64_t>& events, std::atomic<std::uint64_t>& dropped)
      : output_(output), events_(events), dropped_(dropped) {}
  void emit(const PipelineEvent& event) override {
    if (output_ != nullptr && output_->publish(event)) {
      events_.fetch_add(1, std::memory_order_relaxed);
      published_ = true;
    } else {
      dropped_.fetch_add(1, std::memory_order_relaxed);
    }
  }
  bool take_published() { return std::exchange(published_, false); }

 private:
  EngineOutput* output_;
  std::atomic<std::uint64_t>& events_;
  std::atomic<std::uint64_t>& dropped_;
  bool published_ = false;
};

constexpr std::size_t kBatch = 256;
constexpr int kProducerRounds = 4;  // drain_once passes a producer makes per push at most
}  // namespace

bool StreamInput::push(const StreamItem& item) {
  if (!ring_.push(item)) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  engine_.pushed();
  return true;
}

void PipelineEngine::pushed() {
  pending_.fetch_add(1, std::memory_order_seq_cst);
  if (producer_drain_.load(std::memory_order_acquire))
    drain_here();
  else
    wake();
}

void PipelineEngine::drain_here() {
  // Dekker-style with the holder's release below: our count of the item is ordered before our
  // try for draining_, the holder's release before its look at pending_, so either we get
  // draining_ or the holder sees our item and goes round again. Nobody ever waits for anybody.
  // A few rounds at most: a producer must get back to its device, and stop() must get draining_
  // even while producers outpace the pipelines (a flood); a backlog goes to the pipeline thread.
  for (int round = 0; round < kProducerRounds; ++round) {
    if (draining_.exchange(true, std::memory_order_seq_cst)) return;
    // stop() turns producer draining off before its final drain; a late producer leaves the rest
    // to it (or, after it, to nobody, as for any push after stop()).
    if (!producer_drain_.load(std::memory_order_acquire)) {
      draining_.store(false, std::memory_order_seq_cst);
      wake();
      return;
    }
    if (control_pending_.load(std::memory_order_acquire)) apply_controls();
    drain_once();
    draining_.store(false, std::memory_order_seq_cst);
    if (pending_.load(std::memory_order_seq_cst) <= 0) return;
  }
  wake();
}

bool StreamInput::push_sample(const RawSample& sample) {
  StreamItem item;
  item.sample = sample;
  item.sample.stream = id_;
  return push(item);
}

bool StreamInput::push_seed(const StreamSeed& seed) {
  if (seed_pending_.load(std::memory_order_acquire)) return false;
  seed_ = seed;
  seed_pending_.store(true, std::memory_order_release);
  StreamItem item;
  item.is_command = true;
  item.command.kind = StreamCommand::Kind::kSeed;
  if (push(item)) return true;
  seed_pending_.store(false, std::memory_order_release);
  return false;
}

bool StreamInput::push_command(const StreamCommand& command) {
  StreamItem item;
  item.is_command = true;
  item.command = command;
  return push(item);
}

PipelineEngine::PipelineEngine(PipelineConfig config, Options options)
    : config_(std::move(config)), options_(std::move(options)) {
  active_.reserve(kMaxStreams);
  for (auto& slot : slots_) slot.store(nullptr);
}

PipelineEngine::~PipelineEngine() {
  stop();
}

void PipelineEngine::start() {
  if (thread_.joinable()) return;
  stop_.store(false);
  thread_ = std::thread([this] { run(); });
  producer_drain_.store(options_.producer_drain, std::memory_order_release);
}

void PipelineEngine::stop() {
  if (!thread_.joinable()) return;
  producer_drain_.store(false, std::memory_order_release);
  stop_.store(true);
  work_seq_.fetch_add(1);
  work_seq_.notify_one();
  thread_.join();
}

void PipelineEngine::wake() {
  // Handshake with run() through read-modify-writes of sleeping_ (not fences: ThreadSanitizer does
  // not model them). RMWs of one atomic are totally ordered and each reads the latest value: if this
  // one follows the consumer's exchange it reads 1 and wakes it; if it precedes, the consumer's
  // exchange reads from it (release → acquire), so the push above is visible to its re-check.
  if (sleeping_.fetch_add(0, std::memory_order_acq_rel) != 0) {
    work_seq_.fetch_add(1, std::memory_order_release);
    work_seq_.notify_one();
  }
}

Expected<StreamInput*> PipelineEngine::add_stream(const StreamInfo& info) {
  std::lock_guard lock(control_mutex_);
  if (next_id_ >= kMaxStreams) return make_error(Errc::kOutOfRange, "too many streams (max 256)");
  const StreamId id = next_id_;
  auto pipeline = StreamPipeline::create(id, info, config_);
  if (!pipeline) return pipeline.error();
  if (options_.segment_observer) {
    (*pipeline)->set_segment_observer(
        [observer = options_.segment_observer, id](const SegmentResult& r, std::span<const Vec3> acc,
                                                   const EstimatorParams& p) { observer(id, r, acc, p); });
  }
  auto slot = std::make_unique<Slot>();
  slot->input.reset(new StreamInput(*this, id, options_.ring_capacity));
  slot->pipeline = std::move(*pipeline);
  StreamInput* input = slot->input.get();
  slots_[id].store(slot.get(), std::memory_order_release);
  owned_.push_back(std::move(slot));
  ++next_id_;
  controls_.push_back(Control{Control::Kind::kAdd, id, 0});
  control_pending_.store(true, std::memory_order_release);
  wake();
  return input;
}

void PipelineEngine::remove_stream(StreamId id) {
  std::lock_guard lock(control_mutex_);
  controls_.push_back(Control{Control::Kind::kRemove, id, 0});
  control_pending_.store(true, std::memory_order_release);
  wake();
}

void PipelineEngine::set_sample_decimation(StreamId id, std::uint32_t decimation) {
  std::lock_guard lock(control_mutex_);
  controls_.push_back(Control{Control::Kind::kDecimation, id, decimation});
  control_pending_.store(true, std::memory_order_release);
  wake();
}

void PipelineEngine::apply_controls() {
  std::vector<Control> controls;
  {
    std::lock_guard lock(control_mutex_);
    controls.swap(controls_);
    control_pending_.store(false, std::memory_order_release);
  }
  for (const Control& c : controls) {
    Slot* slot = c.id < kMaxStreams ? slots_[c.id].load(std::memory_order_acquire) : nullptr;
    if (slot == nullptr) continue;
    switch (c.kind) {
      case Control::Kind::kAdd:
        active_.push_back(slot);
        break;
      case Control::Kind::kRemove:
        // Samples already queued are still processed (drain_once); the slot stops being served after.
        slot->removed = true;
        break;
      case Control::Kind::kDecimation:
        slot->pipeline->set_sample_decimation(c.decimation);
        break;
    }
  }
}

bool PipelineEngine::drain_once() {
  OutputSink sink(options_.output, events_, dropped_events_);
  bool any = false;
  StreamItem item;
  for (Slot* slot : active_) {
    std::size_t n = 0;
    while (n < kBatch && slot->input->ring_.pop(item)) {
      if (item.is_command && item.command.kind == StreamCommand::Kind::kSeed) {
        // The seed was written before its command was pushed (the ring's release/acquire orders it).
        slot->pipeline->seed(slot->input->seed_, sink);
        slot->input->seed_pending_.store(false, std::memory_order_release);
      } else {
        slot->pipeline->process(item, sink);
      }
      ++n;
    }
    if (n == 0) continue;
    any = true;
    // Release: whoever sees the count (a replay waiting for its last items, counters()) also sees
    // what the output was given for them.
    items_.fetch_add(n, std::memory_order_release);
    pending_.fetch_sub(static_cast<std::int64_t>(n), std::memory_order_relaxed);
    const StreamCounters& c = slot->pipeline->counters();
    slot->samples.store(c.samples, std::memory_order_relaxed);
    slot->rejected.store(c.rejected, std::memory_order_relaxed);
    slot->lost.store(c.lost, std::memory_order_relaxed);
    slot->segments.store(c.segments, std::memory_order_relaxed);
    slot->discarded.store(c.discarded, std::memory_order_relaxed);
    slot->calibrations.store(c.calibrations, std::memory_order_relaxed);
    slot->refusals.store(c.calibration_refusals, std::memory_order_relaxed);
    slot->input->closing_soon_.store(slot->pipeline->closing_soon(), std::memory_order_relaxed);
  }
  std::erase_if(active_, [](Slot* s) { return s->removed && s->input->ring_.read_available() == 0; });
  if (sink.take_published()) options_.output->flush();
  return any;
}

void PipelineEngine::run() {
  while (true) {
    bool worked = false;
    // A producer may be draining (producer_drain): then the items are its, and so is the re-check.
    const bool acquired = !draining_.exchange(true, std::memory_order_seq_cst);
    if (acquired) {
      if (control_pending_.load(std::memory_order_acquire)) apply_controls();
      worked = drain_once();
      draining_.store(false, std::memory_order_seq_cst);
      // A producer that pushed while this thread held draining_ left its item to it (drain_here).
      if (!worked && pending_.load(std::memory_order_seq_cst) > 0) worked = true;
    }
    if (worked) continue;
    if (stop_.load()) break;
    const std::uint32_t seq = work_seq_.load(std::memory_order_acquire);
    sleeping_.exchange(1, std::memory_order_acq_rel);  // see wake()
    bool work = control_pending_.load(std::memory_order_relaxed) || stop_.load();
    // Without producer draining the items are this thread's to notice. With it, they are the
    // producers' unless nobody holds draining_ (a producer handed a backlog over, see drain_here):
    // looking at pending_ while a producer drains would spin.
    if (!producer_drain_.load(std::memory_order_relaxed))
      work = work || pending_.load() > 0;
    else
      work = work || (pending_.load(std::memory_order_seq_cst) > 0 && !draining_.load(std::memory_order_seq_cst));
    if (work && !acquired) {
      // A control change arrived while a producer holds draining_: it applies it at its next
      // batch, or this thread does once the producer lets go (a batch, microseconds).
      sleeping_.store(0, std::memory_order_relaxed);
      std::this_thread::yield();
      continue;
    }
    if (!work) {
      work_seq_.wait(seq, std::memory_order_acquire);
      wakeups_.fetch_add(1, std::memory_order_relaxed);
    }
    sleeping_.store(0, std::memory_order_relaxed);
  }
  // Final drain so nothing queued before stop() is lost. stop() has turned producer draining off,
  // so a producer still inside drain_here finishes its batch and hands over: wait for that (once,
  // at shutdown; a batch is bounded).
  while (draining_.exchange(true, std::memory_order_seq_cst)) std::this_thread::yield();
  if (control_pending_.load()) apply_controls();
  while (drain_once()) {
  }
  draining_.store(false, std::memory_order_seq_cst);
}

EngineCounters PipelineEngine::counters() const {
  return EngineCounters{items_.load(), events_.load(), dropped_events_.load(), wakeups_.load()};
}

StreamCounters PipelineEngine::stream_counters(StreamId id) const {
  StreamCounters c;
  const Slot* slot = id < kMaxStreams ? slots_[id].load(std::memory_order_acquire) : nullptr;
  if (slot == nullptr) return c;
  c.samples = slot->samples.load();
  c.rejected = slot->rejected.load();
  c.lost = slot->lost.load();
  c.segments = slot->segments.load();
  c.discarded = slot->discarded.load();
  c.calibrations = slot->calibrations.load();
  c.calibration_refusals = slot->refusals.load();
  return c;
}

}  // namespace gaitd::core
