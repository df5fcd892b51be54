// Fuzz target: SessionHost, the decoding every replay and offline analysis runs (gaitd --replay,
// gaitctl analyze/export), fed a record sequence the input describes: devices of any registry family
// appear and disappear, bytes arrive either way in any order, commands name any stream, host time
// jumps or goes back. Invariants: no crash, streams are announced before their samples, every sample
// of a stream has a finite device time that does not go back, and a feed without samples explains
// itself.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "daemon/offline/session_host.hpp"
#include "drivers/registry.hpp"

namespace {

using gaitd::offline::FeedRecord;

void check(bool ok) {
  if (!ok) std::abort();
}

struct CheckingSink final : gaitd::offline::StreamSink {
  std::size_t streams = 0;
  std::size_t samples = 0;
  std::map<std::size_t, double> last_t;
  void on_stream(std::size_t stream, const gaitd::core::StreamInfo&) override {
    check(stream <= streams);  // a new stream takes the next index; an old one may be announced again
    if (stream == streams) ++streams;
  }
  void on_sample(std::size_t stream, const gaitd::core::RawSample& sample) override {
    check(stream < streams);
    check(std::isfinite(sample.t));
    auto [it, first] = last_t.try_emplace(stream, sample.t);
    if (!first) {
      check(sample.t >= it->second);
      it->second = sample.t;
    }
    ++samples;
  }
  void on_command(std::size_t stream, const gaitd::core::StreamCommand&) override { check(stream < streams); }
};

// Reads the input front to back; past its end every read gives 0.
struct Input {
  std::span<const std::uint8_t> data;
  std::size_t pos = 0;
  bool done() const { return pos >= data.size(); }
  std::uint8_t byte() { return done() ? 0 : data[pos++]; }
  std::span<const std::uint8_t> take(std::size_t n) {
    n = std::min(n, data.size() - std::min(pos, data.size()));
    const auto piece = data.subspan(pos, n);
    pos += n;
    return piece;
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto families = gaitd::drivers::driver_factories();
  CheckingSink sink;
  gaitd::offline::SessionHost host(sink);
  Input in{std::span<const std::uint8_t>(data, size)};
  std::int64_t host_ns = 1'000'000'000;
  std::uint16_t devices = 0;
  FeedRecord record;
  while (!in.done()) {
    const std::uint8_t op = in.byte();
    record.reset();
    // Time moves on by up to 255 ms, or (rarely) back: captures are written by a real clock, but a
    // file can say anything.
    host_ns += (op & 0x80) ? -static_cast<std::int64_t>(in.byte()) * 1'000'000 : static_cast<std::int64_t>(in.byte()) * 1'000'000;
    record.host_ns = host_ns;
    record.device = devices == 0 ? 0 : static_cast<std::uint16_t>(in.byte() % (devices + 1));
    switch (op % 6) {
      case 0: {
        record.kind = FeedRecord::Kind::kDeviceAdded;
        record.device = devices;
        const std::uint8_t which = in.byte();
        record.driver = which < families.size() * 40 ? std::string(families[which % families.size()]->name) : "nope";
        record.port = "/dev/fuzz" + std::to_string(devices);
        record.name = (which & 1) ? "dev" + std::to_string(devices) : "";
        record.options.source = record.port;
        auto applied = host.apply(record);
        if (applied) {
          ++devices;
        } else {
          check(!applied.error().message.empty());
        }
        continue;
      }
      case 1:
      case 2: {
        record.kind = op % 6 == 1 ? FeedRecord::Kind::kBytesIn : FeedRecord::Kind::kBytesOut;
        const auto piece = in.take(in.byte());
        record.bytes.assign(piece.begin(), piece.end());
        break;
      }
      case 3:
        record.kind = FeedRecord::Kind::kDeviceRemoved;
        break;
      case 4: {
        record.kind = FeedRecord::Kind::kCommand;
        const std::uint8_t kind = in.byte();
        record.command.kind = static_cast<gaitd::core::StreamCommand::Kind>(kind % 4);
        const auto& names = host.stream_names();
        if (!names.empty()) record.streams.push_back(names[in.byte() % names.size()]);
        if (kind & 0x10) record.streams.push_back("no-such/stream");
        record.label = "fuzz";
        break;
      }
      default:
        record.kind = FeedRecord::Kind::kOther;
        break;
    }
    auto applied = host.apply(record);
    if (!applied) check(!applied.error().message.empty());
  }
  host.finish(host_ns);
  if (sink.samples == 0 && devices > 0) check(!host.no_samples().message.empty());
  return 0;
}
