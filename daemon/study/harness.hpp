#pragma once
// The run harness of the paper study: which emulated device measures each of the paper's sensors
// (XS, LS, WR), the seed of each run, and one run of a device through the full stack — the family's
// emulator and real Driver in simulated time (offline::simulate_session, the harness `gaitctl
// simulate` records with), a StreamPipeline per measured stream and configuration.
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/expected.hpp"
#include "core/pipeline/stream_pipeline.hpp"
#include "core/sensor.hpp"
#include "core/sim/sensor_model.hpp"
#include "daemon/study/reproduce.hpp"

namespace gaitd::study {

struct SensorSpec {
  std::string id;      // "xs", "ls", "wr"
  std::string driver;  // registry name
  std::string model;   // emulator model
  std::string stream;  // stream name suffix
  double rate_hz = 0.0;
};

// "xs", "ls" or "wr"; nullptr for any other id.
const SensorSpec* find_sensor(std::string_view id);

// Groups requested sensors by device family (LS and WR share one Shimmer3).
std::vector<std::pair<const SensorSpec*, std::vector<std::string>>> devices_for(const std::vector<std::string>& ids);

// The seed of one run: independent streams per run (an experiment, a static recording) and device.
std::uint64_t run_seed(std::uint64_t seed, std::uint64_t run, const SensorSpec& family);

// The simulated sensor a profile option ("paper-fit", "datasheet") means for sensor `id`, and the
// EmulatorConfig::profile that asks the emulator for it.
Expected<core::sim::SensorProfile> profile_for(const std::string& sensor, const std::string& profile);
std::string emulator_profile(const std::string& profile);

// What one pipeline produced.
struct Collected {
  std::vector<core::SegmentResult> results;
  std::vector<std::vector<double>> acc;  // axis acceleration per result (motion runs only)
  std::vector<core::EstimatorParams> params;
  std::vector<core::CalibrationResult> calibrations;
};

// Runs one device of `family` (all `sensors` must share its driver) on `scenario` for `duration_s`
// of device time; out[sensor][c] is what configs[c] produced on that sensor's stream. keep_acc keeps
// each segment's axis acceleration and estimator parameters (the motion study's profiles).
Expected<void> run_device(const SensorSpec& family, const std::vector<std::string>& sensors,
                          const std::string& scenario, std::uint64_t seed, const std::string& profile,
                          const std::vector<core::PipelineConfig>& configs, bool keep_acc, double duration_s,
                          std::map<std::string, std::vector<Collected>>& out);

// What a reproduction measures each sensor with, for the report's header: the emulated device
// family and model, the stream, the rate, and the simulated sensor (model, range, bandwidth).
struct SensorDescription {
  std::string id;              // "xs", "ls", "wr"
  std::string driver;          // "xsens-mti", "shimmer3"
  std::string emulator_model;  // "mti-legacy", "" = the family's default
  std::string stream;          // stream name suffix, "/acc"
  double rate_hz = 0.0;
  core::SensorInfo sensor;  // of the profile options.profile selects
};
std::vector<SensorDescription> describe_sensors(const ReproduceOptions& options);

}  // namespace gaitd::study
