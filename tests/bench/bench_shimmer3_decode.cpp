// Shimmer3 decode throughput: bytes and samples per second through Shimmer3Session (framing,
// layout decode, timestamp unwrap, RawSample emission) on one core. Results: docs/PERFORMANCE.md
// ("Shimmer3 decode"). Run: build/release/tests/bench/bench_shimmer3_decode
#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "drivers/shimmer3/hints.hpp"
#include "drivers/shimmer3/crc.hpp"
#include "drivers/shimmer3/session.hpp"

namespace {

using gaitd::drivers::SessionOptions;
using gaitd::drivers::SessionSink;
using gaitd::drivers::shimmer3::Shimmer3Session;
using gaitd::drivers::shimmer3::write_crc;

struct CountingSink final : SessionSink {
  std::uint64_t samples = 0;
  double digest = 0.0;
  void on_stream(std::size_t, const gaitd::core::StreamInfo&) override {}
  void on_sample(const gaitd::core::RawSample& s) override {
    ++samples;
    digest += s.acc.x();
  }
};

void put_le16(std::vector<std::uint8_t>& out, int v) {
  out.push_back(static_cast<std::uint8_t>(v & 0xFF));
  out.push_back(static_cast<std::uint8_t>((v >> 8) & 0xFF));
}

std::vector<std::uint8_t> ids(bool gyro) {
  std::vector<std::uint8_t> r = {0x00, 0x01, 0x02};
  if (gyro) r.insert(r.end(), {0x0A, 0x0B, 0x0C});
  r.insert(r.end(), {0x04, 0x05, 0x06, 0x07, 0x09, 0x08});
  return r;
}

std::vector<std::uint8_t> inquiry(bool gyro) {
  std::vector<std::uint8_t> out = {0xFF, 0x02, 0x40, 0x00, 0x98, 0x9B, 0x39, 0x08};
  const auto i = ids(gyro);
  out.push_back(static_cast<std::uint8_t>(i.size()));
  out.push_back(1);
  out.insert(out.end(), i.begin(), i.end());
  return out;
}

// `packets` consecutive packets whose timestamps wrap exactly at the end, so the buffer can be fed
// again and again as one continuous stream.
std::vector<std::uint8_t> stream(std::size_t packets, int ts_bytes, bool gyro, int crc) {
  std::vector<std::uint8_t> out;
  std::uint32_t ts = 0;
  for (std::size_t k = 0; k < packets; ++k) {
    std::vector<std::uint8_t> p = {0x00};
    for (int b = 0; b < ts_bytes; ++b) p.push_back(static_cast<std::uint8_t>((ts >> (8 * b)) & 0xFF));
    const int w = static_cast<int>(k % 97);
    put_le16(p, 2000 + w);
    put_le16(p, 2100 - w);
    put_le16(p, 3000);
    if (gyro)
      for (int g : {-5, 7, 1000}) put_le16(p, g);
    put_le16(p, 16 * w);
    put_le16(p, -320);
    put_le16(p, 6528);
    for (int m : {100, 300, -200}) put_le16(p, m);
    if (crc > 0) {
      std::uint8_t c[2];
      write_crc(p, crc, c);
      p.insert(p.end(), c, c + crc);
    }
    out.insert(out.end(), p.begin(), p.end());
    ts = (ts + 64) & (ts_bytes == 2 ? 0xFFFFu : 0xFFFFFFu);
  }
  return out;
}

void run(benchmark::State& state, Shimmer3Session& session, CountingSink& sink, const std::vector<std::uint8_t>& bytes) {
  constexpr std::size_t kRead = 4096;  // what one read() of a busy rfcomm/pty returns at most
  const std::uint64_t before = sink.samples;
  for (auto _ : state) {
    for (std::size_t pos = 0; pos < bytes.size(); pos += kRead)
      session.on_bytes_in(std::span<const std::uint8_t>(bytes).subspan(pos, std::min(kRead, bytes.size() - pos)), 0);
    benchmark::DoNotOptimize(sink.digest);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) * static_cast<std::int64_t>(bytes.size()));
  state.SetItemsProcessed(static_cast<std::int64_t>(sink.samples - before));
  state.counters["samples/s"] =
      benchmark::Counter(static_cast<double>(sink.samples - before), benchmark::Counter::kIsRate);
  if (session.stats().rejected_bytes != 0) state.SkipWithError("decode rejected bytes: the benchmark stream is wrong");
}

// A raw stream (as `gaitctl decode` sees it): LN + WR + mag, no CRC, 2- or 3-byte timestamps.
void BM_RawStream(benchmark::State& state) {
  const int ts_bytes = static_cast<int>(state.range(0));
  const bool gyro = state.range(1) != 0;
  CountingSink sink;
  SessionOptions options;
  options.hints["inquiry"] = gaitd::drivers::shimmer3::hex_text(inquiry(gyro));
  options.hints["timestamp-bytes"] = std::to_string(ts_bytes);
  Shimmer3Session session(sink, options);
  // 2-byte: 1024 packets per wrap; 3-byte: 2^18 packets per wrap.
  const std::size_t packets = ts_bytes == 2 ? 1024 * 64 : (1u << 24) / 64;
  const auto bytes = stream(packets, ts_bytes, gyro, 0);
  run(state, session, sink, bytes);
}
BENCHMARK(BM_RawStream)->Args({3, 0})->Args({2, 0})->Args({3, 1})->Unit(benchmark::kMillisecond);

// LogAndStream as the driver runs it: 2-byte CRC on every packet.
void BM_LogAndStreamCrc(benchmark::State& state) {
  const int crc = static_cast<int>(state.range(0));
  CountingSink sink;
  Shimmer3Session session(sink, SessionOptions{});
  const auto with_crc = [crc](std::vector<std::uint8_t> b) {
    std::uint8_t c[2];
    write_crc(b, crc, c);
    b.insert(b.end(), c, c + crc);
    return b;
  };
  session.on_bytes_out(std::vector<std::uint8_t>{0x8B, static_cast<std::uint8_t>(crc)});
  session.on_bytes_in(with_crc({0xFF}), 0);
  session.on_bytes_out(std::vector<std::uint8_t>{0x01});
  session.on_bytes_in(with_crc(inquiry(false)), 0);
  session.on_bytes_out(std::vector<std::uint8_t>{0x07});
  session.on_bytes_in(with_crc({0xFF}), 0);
  const auto bytes = stream((1u << 24) / 64, 3, false, crc);
  run(state, session, sink, bytes);
}
BENCHMARK(BM_LogAndStreamCrc)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

}  // namespace
