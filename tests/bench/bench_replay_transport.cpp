// How fast a replay serves recorded device bytes at speed "max" (the `gaitctl analyze` and
// `--replay --speed max` path), from in-memory chunks and from a raw file, and what pacing on the
// injected clock costs per chunk. Results: docs/PERFORMANCE.md, "Transports".
#include <array>
#include <benchmark/benchmark.h>
#include <filesystem>
#include <fstream>
#include <unistd.h>
#include <vector>

#include "core/clock.hpp"
#include "drivers/transport/replay_transport.hpp"

namespace {

using gaitd::drivers::ReplayChunk;
using gaitd::drivers::ReplayTransport;

// Chunks as a capture reader would hand them out: n reads of `size` bytes, 2.5 ms apart.
class MemorySource final : public gaitd::drivers::ReplaySource {
 public:
  MemorySource(std::size_t chunks, std::size_t size) : bytes_(size, 0x5A), chunks_(chunks) {}
  gaitd::Expected<bool> next(ReplayChunk& chunk) override {
    if (index_ == chunks_) return false;
    chunk.host_ns = static_cast<std::int64_t>(index_) * 2'500'000;
    chunk.bytes = bytes_;
    ++index_;
    return true;
  }
  std::string describe() const override { return "memory"; }

 private:
  std::vector<std::uint8_t> bytes_;
  std::size_t chunks_;
  std::size_t index_ = 0;
};

void BM_ReplayChunksMaxSpeed(benchmark::State& state) {
  const auto chunk = static_cast<std::size_t>(state.range(0));
  constexpr std::size_t kChunks = 20'000;
  std::array<std::uint8_t, 4096> buffer{};
  gaitd::core::ManualClock clock;
  std::size_t total = 0;
  for (auto _ : state) {
    auto t = ReplayTransport::create(std::make_unique<MemorySource>(kChunks, chunk), clock, {.speed = 0.0, .name = {}});
    while (true) {
      auto n = (*t)->read(buffer, 0);
      if (!n) break;
      total += *n;
    }
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(total));
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kChunks));
}
BENCHMARK(BM_ReplayChunksMaxSpeed)->Arg(16)->Arg(64)->Arg(512);

// Speed 1 on a ManualClock that jumps to each chunk's due time: the cost of the pacing arithmetic.
void BM_ReplayChunksPaced(benchmark::State& state) {
  constexpr std::size_t kChunks = 20'000;
  std::array<std::uint8_t, 4096> buffer{};
  std::size_t total = 0;
  for (auto _ : state) {
    gaitd::core::ManualClock clock;
    auto t = ReplayTransport::create(std::make_unique<MemorySource>(kChunks, 64), clock, {.speed = 1.0, .name = {}});
    while (true) {
      auto n = (*t)->read(buffer, 0);
      if (!n) break;
      if (*n == 0) clock.set((*t)->next_due_ns());
      total += *n;
    }
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(total));
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kChunks));
}
BENCHMARK(BM_ReplayChunksPaced);

void BM_ReplayRawFileMaxSpeed(benchmark::State& state) {
  const auto path =
      (std::filesystem::temp_directory_path() / ("gaitd_bench_" + std::to_string(::getpid()) + ".raw")).string();
  {
    std::vector<char> data(8 << 20, 0x33);
    std::ofstream(path, std::ios::binary).write(data.data(), static_cast<std::streamsize>(data.size()));
  }
  std::array<std::uint8_t, 4096> buffer{};
  gaitd::core::ManualClock clock;
  std::size_t total = 0;
  for (auto _ : state) {
    auto t = ReplayTransport::open_raw_file(path, clock);
    while (true) {
      auto n = (*t)->read(buffer, 0);
      if (!n) break;
      total += *n;
    }
  }
  std::filesystem::remove(path);
  state.SetBytesProcessed(static_cast<std::int64_t>(total));
}
BENCHMARK(BM_ReplayRawFileMaxSpeed);

}  // namespace
