#include "daemon/offline/simulate.hpp"

#include <atomic>

#include "core/sim/scenario.hpp"
#include "drivers/registry.hpp"
#include "drivers/transport/emulated_transport.hpp"

namespace gaitd::offline {
namespace {

// Mirrors both directions to the callbacks with the simulated time.
class RecordingTransport final : public drivers::Transport {
 public:
  RecordingTransport(drivers::Transport& inner, const core::Clock& clock, const ByteCallback& in,
                     const ByteCallback& out)
      : inner_(inner), clock_(clock), in_(in), out_(out) {}
  Expected<std::size_t> read(std::span<std::uint8_t> buffer, std::int64_t timeout_ns) override {
    auto n = inner_.read(buffer, timeout_ns);
    if (n && *n > 0) {
      bytes_in += *n;
      if (in_) in_(clock_.now_ns(), buffer.first(*n));
    }
    return n;
  }
  Expected<void> write(std::span<const std::uint8_t> bytes) override {
    bytes_out += bytes.size();
    if (out_) out_(clock_.now_ns(), bytes);
    return inner_.write(bytes);
  }
  Expected<void> set_baud(std::uint32_t baud) override { return inner_.set_baud(baud); }
  void flush_input() override { inner_.flush_input(); }
  std::string describe() const override { return inner_.describe(); }
  std::uint64_t bytes_in = 0, bytes_out = 0;

 private:
  drivers::Transport& inner_;
  const core::Clock& clock_;
  const ByteCallback& in_;
  const ByteCallback& out_;
};

// Stops the driver once the samples reach the requested device time.
class StopAtSink final : public drivers::SessionSink {
 public:
  StopAtSink(double until, std::atomic<bool>& stop) : until_(until), stop_(stop) {}
  void on_stream(std::size_t, const core::StreamInfo&) override {}
  void on_sample(const core::RawSample& sample) override {
    ++samples;
    last_t = std::max(last_t, sample.t);
    if (sample.t >= until_) stop_.store(true);
  }
  void on_device_info(const drivers::DeviceInfo& info) override { id = info.id; }
  std::uint64_t samples = 0;
  double last_t = 0.0;
  std::string id;

 private:
  double until_;
  std::atomic<bool>& stop_;
};

}  // namespace

Expected<SimulateResult> simulate_session(const SimulateRequest& request, const ByteCallback& bytes_in,
                                          const ByteCallback& bytes_out) {
  const drivers::DriverFactory* factory = drivers::find_driver(request.device.driver);
  if (factory == nullptr) return make_error(Errc::kInvalidArgument, "unknown driver '" + request.device.driver + "'");
  auto made = factory->make_emulator(request.emulator);
  if (!made) return make_error(Errc::kInvalidArgument, request.device.driver + ": " + made.error().message);
  auto emulator = std::move(*made);
  double duration = request.duration_s;
  if (duration <= 0.0) {
    auto scenario = core::sim::Scenario::parse(request.emulator.scenario, request.emulator.seed);
    if (!scenario) return scenario.error();
    duration = scenario->period();
  }

  core::ManualClock clock(0);
  drivers::EmulatedTransport link(std::move(emulator), clock, "emulate:" + request.emulator.scenario);
  RecordingTransport recording(link, clock, bytes_in, bytes_out);
  std::atomic<bool> stop{false};
  StopAtSink sink(duration, stop);
  auto driver = factory->make_driver(request.device, sink, clock);
  if (auto started = driver->start(recording); !started) return started.error();
  auto streamed = driver->stream(recording, stop);
  if (!streamed && !stop.load()) return streamed.error();
  driver->halt(recording);

  SimulateResult result;
  result.bytes_in = recording.bytes_in;
  result.bytes_out = recording.bytes_out;
  result.samples = sink.samples;
  result.device_seconds = sink.last_t;
  result.device_id = sink.id;
  return result;
}

}  // namespace gaitd::offline
