// Fuzz target: StreamPipeline, motion and gait mode, gyro or accelerometer only, fed samples the
// input describes — rests, swings with rotation and clipped impacts, single arbitrary samples (NaN,
// infinities, huge values, a dropped gyro), lost samples, host time jumps — and commands (device
// lost, recalibration, snapshot, end of input). Two pipelines take the same items: one computes a
// gait stride ahead of its closing sample (the default), one on it (set_compute_ahead(false)).
// Invariants: no crash, both publish the same events (DISTANCE compared as encoded for clients),
// and every published segment is well formed. Input layout: 2 configuration bytes, then records of
// 1 opcode byte + 5 payload bytes.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "core/pipeline/stream_pipeline.hpp"
#include "proto/messages/encode.hpp"

namespace {

using namespace gaitd::core;

void check(bool ok) {
  if (!ok) std::abort();
}

// What a pipeline published, as comparable text: DISTANCE as a client reads it, the rest by kind.
struct Recording final : EventSink {
  std::vector<std::string> events;
  void emit(const PipelineEvent& e) override {
    if (const auto* r = std::get_if<SegmentResult>(&e)) {
      check(r->samples >= 1 && r->t_start <= r->t_end);
      check(std::isfinite(r->t_start) && std::isfinite(r->t_end) && std::isfinite(r->duration));
      const MethodEstimate& primary = r->estimates[static_cast<std::size_t>(r->primary)];
      if (r->valid) check(primary.present && primary.finite && primary.vector.allFinite());
      if (r->stride.present && r->valid)
        check(std::isfinite(r->stride.length) && std::isfinite(r->stride.vertical) &&
              std::isfinite(r->stride.clearance) && r->stride.length >= 0.0);
      events.push_back(gaitd::proto::encode_distance(*r, "s", std::nullopt));
    } else if (const auto* b = std::get_if<BoutResult>(&e)) {
      check(b->valid_strides <= b->strides && b->t_start <= b->t_end);
      events.push_back("bout " + std::to_string(b->bout) + " " + std::to_string(b->strides) + " " +
                       std::to_string(b->distance));
    } else if (const auto* s = std::get_if<SegmentEventInfo>(&e)) {
      events.push_back("segment " + std::to_string(s->segment) + " " + std::to_string(static_cast<int>(s->state)));
    } else {
      events.push_back("kind " + std::to_string(e.index()));
    }
  }
};

// A small deterministic noise source (the input chooses its seed).
struct Noise {
  std::uint32_t state;
  double next() {
    state = state * 1664525u + 1013904223u;
    return static_cast<double>(state >> 8) / static_cast<double>(1u << 24) - 0.5;
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  static constexpr double kRates[] = {100.0, 200.0, 400.0, 60.0};
  const double fs = kRates[data[0] % 4];
  const bool gait = (data[0] & 0x04) == 0;
  const bool gyro = (data[0] & 0x08) == 0;
  PipelineConfig config;
  config.segmentation.mode = gait ? SegmentationMode::kGait : SegmentationMode::kMotion;
  config.axis = (data[0] & 0x10) != 0 ? Axis::kZ : Axis::kTravel;
  if ((data[0] & 0x20) != 0) config.attitude.source = AttitudeSource::kAccelerometer;
  if ((data[0] & 0x40) != 0) config.ofi.fc = 0.1;  // no cut-off search

  StreamInfo info;
  info.name = "fuzz/acc";
  info.device = "fuzz";
  info.driver = "fuzz";
  info.accel.range = 16.0 * 9.80665;
  info.accel.noise_density = 0.0012;
  info.accel.bandwidth_hz = 0.4 * fs;
  info.accel.rate_hz = fs;
  info.has_gyro = gyro;
  info.gyro_range = gyro ? 35.0 : 0.0;
  auto ahead = StreamPipeline::create(0, info, config);
  auto closing = StreamPipeline::create(0, info, config);
  check(ahead.has_value() && closing.has_value());
  (*closing)->set_compute_ahead(false);
  Recording seen_ahead, seen_closing;

  Noise noise{data[1]};
  double t = 0.0;
  std::int64_t host = 1'000'000'000;
  std::uint32_t lost = 0;
  std::size_t fed = 0;
  // with_gyro false: this sample without its gyro reading (a stream whose gyro drops out).
  auto feed = [&](const Vec3& acc, const Vec3& w, std::uint32_t flags, bool with_gyro = true) {
    RawSample s;
    t += 1.0 / fs;
    host += static_cast<std::int64_t>(1e9 / fs);
    s.t = t;
    s.host_ns = host;
    s.acc = acc;
    s.gyro = w;
    s.flags = flags | (gyro && with_gyro ? kGyroValid : 0u);
    s.lost_before = lost;
    lost = 0;
    (*ahead)->process_sample(s, seen_ahead);
    (*closing)->process_sample(s, seen_closing);
    ++fed;
  };
  const Vec3 g(0.0, 0.0, 9.80665);
  for (std::size_t i = 2; i + 6 <= size && fed < 40'000; i += 6) {
    const std::uint8_t op = data[i];
    const std::uint8_t* p = data + i + 1;
    switch (op % 6) {
      case 0:
      case 1: {  // a rest of p[0]+1 samples: gravity, a little noise, a gyro bias
        const double sigma = 0.002 * (1 + p[1] % 8);
        const Vec3 bias = Vec3(p[2] - 128.0, p[3] - 128.0, p[4] - 128.0) * 1e-5;
        for (int k = 0; k <= p[0]; ++k)
          feed(g + sigma * Vec3(noise.next(), noise.next(), noise.next()),
               bias + 1e-3 * Vec3(noise.next(), noise.next(), noise.next()), 0);
        break;
      }
      case 2:
      case 3: {  // a swing of p[0]+1 samples: a forward-and-up pulse, a pitch, an impact that may clip
        const int n = p[0] + 1;
        const double amplitude = 0.5 + p[1] / 16.0, pitch = (p[2] - 128) / 32.0;
        const bool clip = (p[3] & 1) != 0;
        for (int k = 0; k < n; ++k) {
          const double u = static_cast<double>(k) / n, s = std::sin(2.0 * std::numbers::pi * u);
          Vec3 acc = g + amplitude * Vec3(s, 0.1 * s, 0.5 * std::sin(4.0 * std::numbers::pi * u));
          std::uint32_t flags = 0;
          if (clip && k + 3 >= n && k + 1 < n) {
            acc.z() = info.accel.range;
            flags |= kDeviceClipped;
          }
          feed(acc, Vec3(0.0, pitch * std::sin(2.0 * std::numbers::pi * u), 0.01 * pitch), flags);
        }
        break;
      }
      case 4: {  // one sample of anything
        static constexpr double kSpecial[] = {std::numeric_limits<double>::quiet_NaN(),
                                              std::numeric_limits<double>::infinity(), -1e300, 1e7};
        Vec3 acc = g + Vec3(p[0] - 128.0, p[1] - 128.0, p[2] - 128.0) * 0.5;
        if (p[3] % 16 < 4) acc[p[4] % 3] = kSpecial[p[3] % 4];
        Vec3 w = Vec3(p[1] - 128.0, p[2] - 128.0, p[0] - 128.0) * 0.3;  // up to ±38 rad/s: beyond the range
        if (p[3] % 16 == 4) w[p[4] % 3] = kSpecial[p[4] % 4];
        feed(acc, w, (p[3] & 0x20) != 0 ? kGyroClipped : 0u, (p[3] & 0x40) == 0);
        break;
      }
      case 5: {  // lost samples, a time jump, or a command
        switch (p[0] % 6) {
          case 0:
            lost = p[1];
            t += p[1] / fs;
            break;
          case 1:
            host += (p[1] - 128) * 10'000'000LL;  // the host clock jumps either way
            break;
          default: {
            static constexpr StreamCommand::Kind kKinds[] = {StreamCommand::Kind::kDeviceLost,
                                                             StreamCommand::Kind::kCalibrate,
                                                             StreamCommand::Kind::kSnapshot,
                                                             StreamCommand::Kind::kEndOfInput};
            StreamCommand command;
            command.kind = kKinds[p[0] % 6 - 2];
            command.host_ns = host;
            (*ahead)->process_command(command, seen_ahead);
            (*closing)->process_command(command, seen_closing);
          }
        }
        break;
      }
    }
  }
  check(seen_ahead.events == seen_closing.events);
  if (std::getenv("GAITD_FUZZ_VERBOSE") != nullptr) {  // what a seed reaches
    std::size_t distances = 0;
    for (const std::string& e : seen_ahead.events) distances += e.starts_with("{") ? 1 : 0;
    std::fprintf(stderr, "%zu samples, %zu events, %zu DISTANCE, %llu computed ahead\n", fed,
                 seen_ahead.events.size(), distances,
                 static_cast<unsigned long long>((*ahead)->counters().computed_ahead));
  }
  return 0;
}
