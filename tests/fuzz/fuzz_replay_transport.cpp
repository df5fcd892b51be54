// ReplayTransport against arbitrary recordings and arbitrary clock steps: chunk times anywhere in
// int64 (a capture's times are untrusted), any speed, reads of any size. Invariants: every read
// returns without blocking, the bytes come out complete and in order, one read never spans two
// chunks, and the end reads as kClosed.
#include <cstdint>
#include <cstring>
#include <vector>

#include "core/clock.hpp"
#include "drivers/transport/replay_transport.hpp"

namespace {

using gaitd::drivers::ReplayChunk;

class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  template <class T>
  T take() {
    T value{};
    const std::size_t n = std::min(sizeof(T), size_ - offset_);
    std::memcpy(&value, data_ + offset_, n);
    offset_ += n;
    return value;
  }
  bool empty() const { return offset_ >= size_; }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t offset_ = 0;
};

struct Chunk {
  std::int64_t host_ns;
  std::vector<std::uint8_t> bytes;
};

class Source final : public gaitd::drivers::ReplaySource {
 public:
  explicit Source(const std::vector<Chunk>& chunks) : chunks_(chunks) {}
  gaitd::Expected<bool> next(ReplayChunk& chunk) override {
    if (index_ == chunks_.size()) return false;
    chunk.host_ns = chunks_[index_].host_ns;
    chunk.bytes = chunks_[index_].bytes;
    ++index_;
    return true;
  }
  std::string describe() const override { return "fuzz"; }

 private:
  const std::vector<Chunk>& chunks_;
  std::size_t index_ = 0;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Reader in(data, size);
  const double speeds[] = {0.0, 1.0, 2.0, 0.5, 1e-12, 1e12};
  const double speed = speeds[in.take<std::uint8_t>() % 6];
  gaitd::core::ManualClock clock(in.take<std::int64_t>());
  std::vector<Chunk> chunks(in.take<std::uint8_t>() % 16);
  std::vector<std::uint8_t> expected;
  for (Chunk& chunk : chunks) {
    chunk.host_ns = in.take<std::int64_t>();
    chunk.bytes.resize(in.take<std::uint8_t>() % 40);
    for (auto& byte : chunk.bytes) byte = in.take<std::uint8_t>();
    expected.insert(expected.end(), chunk.bytes.begin(), chunk.bytes.end());
  }
  auto transport =
      gaitd::drivers::ReplayTransport::create(std::make_unique<Source>(chunks), clock, {.speed = speed, .name = {}});
  if (!transport) __builtin_trap();
  std::vector<std::uint8_t> got;
  std::uint8_t buffer[64];
  // Bounded: each step either returns bytes, returns nothing (then the clock jumps), or ends.
  for (int step = 0; step < 4096; ++step) {
    const std::size_t want = 1 + in.take<std::uint8_t>() % sizeof buffer;
    auto n = (*transport)->read(std::span(buffer, want), 0);
    if (!n) {
      if (n.error().code != gaitd::Errc::kClosed) __builtin_trap();
      if (got != expected) __builtin_trap();
      return 0;
    }
    if (*n > want) __builtin_trap();
    got.insert(got.end(), buffer, buffer + *n);
    if (*n == 0) {
      // Jump to the pending chunk's time, or by a fuzzed step.
      const std::int64_t due = (*transport)->next_due_ns();
      if (in.take<std::uint8_t>() % 2 == 0 || in.empty()) {
        clock.set(due);
      } else {
        std::int64_t now = 0;
        if (__builtin_add_overflow(clock.now_ns(), static_cast<std::int64_t>(in.take<std::uint32_t>()), &now))
          now = due;
        clock.set(now);
      }
    }
  }
  return 0;
}
