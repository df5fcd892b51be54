#include "daemon/study/harness.hpp"

#include <algorithm>
#include <atomic>
#include <memory>

#include "core/sim/paper_fit.hpp"
#include "daemon/offline/simulate.hpp"

namespace gaitd::study {
namespace {

// XS = legacy MTi (the paper's MTi-G generation) at 120 Hz; LS and WR = the two accelerometers of
// one Shimmer3 at 512 Hz (the paper recorded them simultaneously, §3).
const std::array<SensorSpec, 3> kSensors = {{
    {"xs", "xsens-mti", "mti-legacy", "/acc", 120.0},
    {"ls", "shimmer3", "", "/accel_ln", 512.0},
    {"wr", "shimmer3", "", "/accel_wr", 512.0},
}};

class CollectSink final : public core::EventSink {
 public:
  explicit CollectSink(Collected& out) : out_(out) {}
  void emit(const core::PipelineEvent& event) override {
    if (const auto* r = std::get_if<core::SegmentResult>(&event)) out_.results.push_back(*r);
    if (const auto* c = std::get_if<core::CalibrationResult>(&event)) out_.calibrations.push_back(*c);
  }

 private:
  Collected& out_;
};

struct Tap {
  std::string sensor;
  std::size_t config = 0;  // index into the run's pipeline configurations
  std::unique_ptr<core::StreamPipeline> pipeline;
  std::unique_ptr<CollectSink> sink;
  Collected* out = nullptr;
};

// Session sink: creates the pipelines of the streams we measure and feeds them every sample
// (simulate_session ends the run at the requested device time; a failed pipeline ends it early).
class RunSink final : public drivers::SessionSink {
 public:
  RunSink(std::vector<std::string> sensors, const std::vector<core::PipelineConfig>& configs, bool keep_acc,
          std::atomic<bool>& stop, std::map<std::string, std::vector<Collected>>& out)
      : sensors_(std::move(sensors)), configs_(configs), keep_acc_(keep_acc), stop_(stop), out_(out) {}

  void on_stream(std::size_t index, const core::StreamInfo& info) override {
    for (const auto& id : sensors_) {
      const SensorSpec* spec = find_sensor(id);
      const std::string& name = info.name;
      if (name.size() < spec->stream.size() ||
          name.compare(name.size() - spec->stream.size(), spec->stream.size(), spec->stream) != 0)
        continue;
      auto& slots = out_[id];
      slots.resize(configs_.size());
      auto& taps = taps_[index];
      taps.clear();
      for (std::size_t c = 0; c < configs_.size(); ++c) {
        auto pipeline = core::StreamPipeline::create(static_cast<core::StreamId>(index), info, configs_[c]);
        if (!pipeline) {
          error_ = pipeline.error();
          stop_.store(true);
          return;
        }
        Tap tap;
        tap.sensor = id;
        tap.config = c;
        tap.out = &slots[c];
        tap.sink = std::make_unique<CollectSink>(slots[c]);
        tap.pipeline = std::move(*pipeline);
        if (keep_acc_) {
          Collected* out = tap.out;
          const int axis = static_cast<int>(configs_[c].axis);
          tap.pipeline->set_segment_observer([out, axis](const core::SegmentResult&, std::span<const core::Vec3> acc,
                                                         const core::EstimatorParams& params) {
            std::vector<double> z(acc.size());
            for (std::size_t k = 0; k < acc.size(); ++k) z[k] = acc[k][axis];
            out->acc.push_back(std::move(z));
            out->params.push_back(params);
          });
        }
        taps.push_back(std::move(tap));
      }
    }
  }
  void on_sample(const core::RawSample& sample) override {
    auto it = taps_.find(sample.stream);
    if (it == taps_.end()) return;
    for (auto& tap : it->second) tap.pipeline->process_sample(sample, *tap.sink);
  }
  const Error& error() const { return error_; }

 private:
  std::vector<std::string> sensors_;
  const std::vector<core::PipelineConfig>& configs_;
  bool keep_acc_;
  std::atomic<bool>& stop_;
  std::map<std::string, std::vector<Collected>>& out_;
  std::map<std::size_t, std::vector<Tap>> taps_;
  Error error_;
};

std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t a, std::uint64_t b) {
  // splitmix64 of the combination: independent streams per experiment and device.
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * (a * 131 + b + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace

const SensorSpec* find_sensor(std::string_view id) {
  for (const auto& s : kSensors)
    if (s.id == id) return &s;
  return nullptr;
}

std::vector<std::pair<const SensorSpec*, std::vector<std::string>>> devices_for(const std::vector<std::string>& ids) {
  std::vector<std::pair<const SensorSpec*, std::vector<std::string>>> out;
  for (const auto& id : ids) {
    const SensorSpec* s = find_sensor(id);
    auto it = std::find_if(out.begin(), out.end(), [&](const auto& d) { return d.first->driver == s->driver; });
    if (it == out.end())
      out.push_back({s, {id}});
    else
      it->second.push_back(id);
  }
  return out;
}

Expected<core::sim::SensorProfile> profile_for(const std::string& sensor, const std::string& profile) {
  if (profile == "paper-fit") return core::sim::paper_fit_profile(sensor);
  return core::sim::sensor_profile(sensor + ":noise");
}

std::string emulator_profile(const std::string& profile) {
  return profile == "datasheet" ? "noise" : profile;
}

std::uint64_t run_seed(std::uint64_t seed, std::uint64_t run, const SensorSpec& family) {
  return mix_seed(seed, run, &family == &kSensors[0] ? 0 : 1);
}

Expected<void> run_device(const SensorSpec& family, const std::vector<std::string>& sensors,
                          const std::string& scenario, std::uint64_t seed, const std::string& profile,
                          const std::vector<core::PipelineConfig>& configs, bool keep_acc, double duration_s,
                          std::map<std::string, std::vector<Collected>>& out) {
  offline::SimulateRequest request;
  request.device.driver = family.driver;
  request.device.port = "emulate:" + scenario;
  request.device.rate_hz = family.rate_hz;
  if (family.driver == "shimmer3") request.device.family["wr_range_g"] = 8.0;  // Table 3: WR at ±8 g
  request.emulator.model = family.model;
  request.emulator.scenario = scenario;
  request.emulator.seed = seed;
  request.emulator.repeat = true;
  request.emulator.profile = profile;
  request.emulator.rate_hz = family.rate_hz;
  request.duration_s = duration_s;
  std::atomic<bool> stop{false};
  RunSink sink(sensors, configs, keep_acc, stop, out);
  auto ran = offline::simulate_session(request, sink, stop);
  if (!sink.error().message.empty()) return sink.error();
  if (!ran) return ran.error();
  for (const auto& id : sensors)
    if (out.find(id) == out.end())
      return make_error(Errc::kProtocol,
                        family.driver + ": the device published no '" + find_sensor(id)->stream + "' stream");
  return {};
}

std::vector<SensorDescription> describe_sensors(const ReproduceOptions& options) {
  std::vector<SensorDescription> out;
  for (const auto& id : options.sensors) {
    const SensorSpec* spec = find_sensor(id);
    if (spec == nullptr) continue;
    SensorDescription d{spec->id, spec->driver, spec->model, spec->stream, spec->rate_hz, {}};
    if (auto profile = profile_for(id, options.profile)) d.sensor = profile->info;
    out.push_back(std::move(d));
  }
  return out;
}

}  // namespace gaitd::study
