// Decode throughput of the Xsens session (framing, checksum, payload parsing, timing checks, sample
// emission) on MTData2 and legacy MTData streams, fed in 4 KiB reads as the driver does.
// Results: docs/PERFORMANCE.md "Xsens decode".
#include <benchmark/benchmark.h>
#include <random>
#include <vector>

#include "drivers/xsens_mti/messages.hpp"
#include "drivers/xsens_mti/mtdata2.hpp"
#include "drivers/xsens_mti/session.hpp"
#include "drivers/xsens_mti/xbus.hpp"

namespace {

using namespace gaitd;                  // NOLINT(google-build-using-namespace)
using namespace gaitd::drivers::xsens;  // NOLINT(google-build-using-namespace)
using Bytes = std::vector<std::uint8_t>;

class CountingSink final : public drivers::SessionSink {
 public:
  void on_stream(std::size_t, const core::StreamInfo&) override {}
  void on_sample(const core::RawSample& s) override {
    ++samples;
    sum += s.acc.z();
  }
  std::uint64_t samples = 0;
  double sum = 0.0;
};

constexpr std::size_t kStreamBytes = 8 << 20;
constexpr std::size_t kRead = 4096;

core::Vec3 noisy(std::mt19937_64& rng, const core::Vec3& mean, double sigma) {
  std::normal_distribution<double> n(0.0, sigma);
  return mean + core::Vec3(n(rng), n(rng), n(rng));
}

// The driver's MTData2 configuration at 400 Hz (magnetometer in every fourth message).
Bytes mtdata2_stream() {
  std::mt19937_64 rng(1);
  const std::vector<OutputEntry> entries = {{xdi::kPacketCounter, 0xFFFF}, {xdi::kSampleTimeFine, 0xFFFF},
                                            {xdi::kAcceleration, 400},     {xdi::kRateOfTurn, 400},
                                            {xdi::kMagneticField, 100},    {xdi::kStatusWord, 0xFFFF}};
  Bytes out = make_frame(mid::kOutputConfigurationAck, serialize_output_configuration(entries));
  Bytes p, w;
  for (std::uint32_t k = 0; out.size() < kStreamBytes; ++k) {
    p.clear();
    w.clear();
    put_u16(w, static_cast<std::uint16_t>(k));
    put_packet(p, xdi::kPacketCounter, w);
    w.clear();
    put_u32(w, 25 * k);
    put_packet(p, xdi::kSampleTimeFine, w);
    put_vec3_packet(p, xdi::kAcceleration, noisy(rng, {0, 0, 9.81}, 0.02));
    put_vec3_packet(p, xdi::kRateOfTurn, noisy(rng, {0, 0, 0}, 0.005));
    if (k % 4 == 0) put_vec3_packet(p, xdi::kMagneticField, noisy(rng, {0.41, 0, -0.91}, 0.001));
    w.clear();
    put_u32(w, 1);
    put_packet(p, xdi::kStatusWord, w);
    append_frame(out, mid::kMtData2, p);
  }
  return out;
}

// The driver's legacy configuration: calibrated acc/gyr/mag float32 + sample counter (43-byte frames).
Bytes legacy_stream() {
  std::mt19937_64 rng(2);
  Configuration c;
  c.device_id = c.master_id = 0x00300543;
  c.period = 960;
  c.output_mode = 0x0002;
  c.output_settings = 0x00000001;
  c.data_length = 38;
  Bytes out = make_frame(mid::kConfiguration, c.serialize());
  Bytes p;
  for (std::uint32_t k = 0; out.size() < kStreamBytes; ++k) {
    p.clear();
    for (const core::Vec3& v :
         {noisy(rng, {0, 0, 9.81}, 0.02), noisy(rng, {0, 0, 0}, 0.005), noisy(rng, {0.41, 0, -0.91}, 0.001)})
      for (int i = 0; i < 3; ++i) write_real(p, v[i], Precision::kFloat32);
    put_u16(p, static_cast<std::uint16_t>(k));
    append_frame(out, mid::kMtData, p);
  }
  return out;
}

void decode(benchmark::State& state, const Bytes& stream) {
  std::uint64_t samples = 0;
  for (auto _ : state) {
    CountingSink sink;
    XsensSession session(sink, {});
    for (std::size_t i = 0; i < stream.size(); i += kRead)
      session.on_bytes_in(std::span(stream).subspan(i, std::min(kRead, stream.size() - i)), 0);
    if (session.stats().rejected_bytes != 0 || session.stats().lost_samples != 0)
      state.SkipWithError("stream did not decode cleanly");
    samples += sink.samples;
    benchmark::DoNotOptimize(sink.sum);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * stream.size()));
  state.counters["samples/s"] = benchmark::Counter(double(samples), benchmark::Counter::kIsRate);
  state.counters["bytes/sample"] = double(stream.size()) / (double(samples) / double(state.iterations()));
}

void BM_DecodeMtData2(benchmark::State& state) {
  static const Bytes stream = mtdata2_stream();
  decode(state, stream);
}
BENCHMARK(BM_DecodeMtData2)->Unit(benchmark::kMillisecond);

void BM_DecodeLegacyMtData(benchmark::State& state) {
  static const Bytes stream = legacy_stream();
  decode(state, stream);
}
BENCHMARK(BM_DecodeLegacyMtData)->Unit(benchmark::kMillisecond);

// Framing and checksums alone, for comparison (what the rest of the session costs).
void BM_FrameOnly(benchmark::State& state) {
  static const Bytes stream = mtdata2_stream();
  for (auto _ : state) {
    Framer framer;
    std::uint64_t frames = 0;
    for (std::size_t i = 0; i < stream.size(); i += kRead)
      framer.push(std::span(stream).subspan(i, std::min(kRead, stream.size() - i)), [&](const Frame&) { ++frames; });
    benchmark::DoNotOptimize(frames);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * stream.size()));
}
BENCHMARK(BM_FrameOnly)->Unit(benchmark::kMillisecond);

}  // namespace
