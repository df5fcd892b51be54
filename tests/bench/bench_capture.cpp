// Capture writer and reader throughput (docs/PERFORMANCE.md "Capture"): MB/s and records/s for
// device-byte records of typical sizes, and raw CRC-32C speed for comparison (every record byte is
// CRC'd once on write and once on read).
#include <benchmark/benchmark.h>
#include <filesystem>
#include <random>
#include <unistd.h>
#include <vector>

#include "core/clock.hpp"
#include "proto/capture/reader.hpp"
#include "proto/capture/writer.hpp"

namespace {

using namespace gaitd::proto::capture;
namespace fs = std::filesystem;

fs::path make_temp_dir() {
  std::string tmpl = (fs::temp_directory_path() / "gaitd-bench-XXXXXX").string();
  if (::mkdtemp(tmpl.data()) == nullptr) std::abort();
  return tmpl;
}

std::vector<std::uint8_t> payload(std::size_t n) {
  std::mt19937 rng(1);
  std::vector<std::uint8_t> v(n);
  for (auto& b : v) b = static_cast<std::uint8_t>(rng());
  return v;
}

// Appends bytes_in records of state.range(0) bytes, as the capture thread does for device reads.
// Files rotate at 64 MiB and are deleted as they close, so the disk holds at most two.
void BM_CaptureWrite(benchmark::State& state) {
  const fs::path dir = make_temp_dir();
  const auto bytes = payload(static_cast<std::size_t>(state.range(0)));
  WriterOptions o;
  o.directory = dir;
  o.base_name = "bench";
  o.max_file_bytes = 64u << 20;
  o.on_new_file = [&](CaptureWriter&) -> gaitd::Expected<void> {
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().filename() != "bench.gaitcap") fs::remove(e.path());
    return {};
  };
  auto writer = CaptureWriter::create(o, CaptureMetadata{}, gaitd::core::SteadyClock::instance());
  if (!writer) {
    state.SkipWithError(writer.error().message.c_str());
    return;
  }
  std::int64_t t = 0;
  for (auto _ : state) {
    if (!(*writer)->bytes_in(0, ++t, bytes)) {
      state.SkipWithError("write failed");
      break;
    }
    (void)(*writer)->poll();
  }
  (void)(*writer)->close();
  state.SetBytesProcessed(state.iterations() * state.range(0));
  state.SetItemsProcessed(state.iterations());
  fs::remove_all(dir);
}
BENCHMARK(BM_CaptureWrite)->Arg(32)->Arg(256)->Arg(4096)->Unit(benchmark::kNanosecond);

// Reads a 32 MiB capture of state.range(0)-byte records from a file (page cache warm).
void BM_CaptureRead(benchmark::State& state) {
  const fs::path dir = make_temp_dir();
  const auto bytes = payload(static_cast<std::size_t>(state.range(0)));
  WriterOptions o;
  o.directory = dir;
  o.base_name = "bench";
  fs::path file;
  std::int64_t records = 0;
  {
    auto writer = CaptureWriter::create(o, CaptureMetadata{}, gaitd::core::SteadyClock::instance());
    if (!writer) {
      state.SkipWithError(writer.error().message.c_str());
      return;
    }
    for (std::size_t written = 0; written < (32u << 20); written += bytes.size() + 20, ++records)
      (void)(*writer)->bytes_in(0, records, bytes);
    (void)(*writer)->close();
    file = (*writer)->stats().file;
  }
  const auto size = static_cast<std::int64_t>(fs::file_size(file));
  for (auto _ : state) {
    auto reader = CaptureReader::open(file);
    RecordView v;
    std::uint64_t sum = 0;
    while (reader->next(v)) sum += v.payload.size();
    benchmark::DoNotOptimize(sum);
    if (!reader->status()) state.SkipWithError("read failed");
  }
  state.SetBytesProcessed(state.iterations() * size);
  state.SetItemsProcessed(state.iterations() * records);
  fs::remove_all(dir);
}
BENCHMARK(BM_CaptureRead)->Arg(32)->Arg(256)->Arg(4096)->Unit(benchmark::kMillisecond);

void BM_Crc32c(benchmark::State& state) {
  const auto bytes = payload(64 * 1024);
  for (auto _ : state) benchmark::DoNotOptimize(crc32c(bytes));
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(bytes.size()));
}
BENCHMARK(BM_Crc32c);

}  // namespace
