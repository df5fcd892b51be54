#include "daemon/offline/simulate.hpp"

#include <algorithm>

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

// Counts what the session decoded, passes it on, and stops the driver once the samples reach the
// requested device time.
class StopAtSink final : public drivers::SessionSink {
 public:
  StopAtSink(double until, std::atomic<bool>& stop, drivers::SessionSink* next)
      : until_(until), stop_(stop), next_(next) {}
  void on_stream(std::size_t index, const core::StreamInfo& info) override {
    if (next_) next_->on_stream(index, info);
  }
  void on_sample(const core::RawSample& sample) override {
    ++samples;
    last_t = std::max(last_t, sample.t);
    if (sample.t >= until_) stop_.store(true);
    if (next_) next_->on_sample(sample);
  }
  void on_device_info(const drivers::DeviceInfo& info) override {
    id = info.id;
    if (next_) next_->on_device_info(info);
  }
  void on_device_message(std::string_view text) override {
    if (next_) next_->on_device_message(text);
  }
  std::uint64_t samples = 0;
  double last_t = 0.0;
  std::string id;

 private:
  double until_;
  std::atomic<bool>& stop_;
  drivers::SessionSink* next_;
};

Expected<SimulateResult> run_session(const SimulateRequest& request, drivers::SessionSink* next,
                                     std::atomic<bool>& stop, const ByteCallback& bytes_in,
                                     const ByteCallback& bytes_out) {
  const std::string& name = request.device.driver;
  const drivers::DriverFactory* factory = drivers::find_driver(name);
  if (factory == nullptr) return make_error(Errc::kUnsupported, "driver '" + name + "' is not built in");
  auto made = factory->make_emulator(request.emulator);
  if (!made)
    return make_error(Errc::kUnsupported,
                      name + ": no emulator for model '" + request.emulator.model + "'" +
                          (request.emulator.profile.empty() ? "" : " with profile '" + request.emulator.profile + "'") +
                          ": " + made.error().message);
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
  StopAtSink sink(duration, stop, next);
  auto driver = factory->make_driver(request.device, sink, clock);
  if (auto started = driver->start(recording); !started)
    return make_error(started.error().code, name + " handshake: " + started.error().message);
  auto streamed = driver->stream(recording, stop);
  if (!streamed && !stop.load())
    return make_error(streamed.error().code, name + " stream: " + streamed.error().message);
  driver->halt(recording);

  SimulateResult result;
  result.bytes_in = recording.bytes_in;
  result.bytes_out = recording.bytes_out;
  result.samples = sink.samples;
  result.device_seconds = sink.last_t;
  result.device_id = sink.id;
  return result;
}

}  // namespace

Expected<SimulateResult> simulate_session(const SimulateRequest& request, const ByteCallback& bytes_in,
                                          const ByteCallback& bytes_out) {
  std::atomic<bool> stop{false};
  return run_session(request, nullptr, stop, bytes_in, bytes_out);
}

Expected<SimulateResult> simulate_session(const SimulateRequest& request, drivers::SessionSink& sink,
                                          std::atomic<bool>& stop, const ByteCallback& bytes_in,
                                          const ByteCallback& bytes_out) {
  return run_session(request, &sink, stop, bytes_in, bytes_out);
}

bool walk_scenario(const std::string& scenario) {
  return scenario == "walk" || scenario.rfind("walk:", 0) == 0;
}

std::vector<drivers::DeviceConfig> simulated_devices(const std::string& scenario) {
  drivers::DeviceConfig xsens;
  xsens.driver = "xsens-mti";
  drivers::DeviceConfig shimmer;
  shimmer.driver = "shimmer3";
  if (walk_scenario(scenario)) {
    // A walker with an IMU on each foot, the same walk (seed): an MTi-100 with a foot-worthy profile
    // (±16 g, ±2000 °/s) at 200 Hz, and a Shimmer3 with its gyro and the wide-range accelerometer at
    // ±16 g at 256 Hz (the ±2 g LN accelerometer saturates at every heel strike, and says so).
    xsens.port = "emulate:" + scenario + ",model=mti-100,sensor=mti,seed=1";
    xsens.rate_hz = 200.0;
    shimmer.port = "emulate:" + scenario + ",model=shimmer3-ls,seed=1";
    shimmer.rate_hz = 256.0;
    shimmer.family["wr_range_g"] = 16.0;
    shimmer.sensors = {"accel_ln", "accel_wr", "gyro", "mag"};
    return {xsens, shimmer};
  }
  xsens.port = "emulate:" + scenario + ",model=mti-legacy,seed=1";
  xsens.rate_hz = 120.0;
  shimmer.port = "emulate:" + scenario + ",model=shimmer3-ls,seed=2";
  shimmer.rate_hz = 512.0;
  return {xsens, shimmer};
}

}  // namespace gaitd::offline
