#pragma once
// The sensor side of the simulator: Table 3 profiles and a seeded accelerometer model with a
// mounting rotation and gravity. Used by the emulators, the tests and the paper reproduction.
#include <cstdint>
#include <random>
#include <string>
#include <string_view>

#include "core/expected.hpp"
#include "core/sensor.hpp"
#include "core/sim/scenario.hpp"

namespace gaitd::core::sim {

// A sensor profile: Table 3 ("datasheet") plus the error terms the datasheets omit.
struct SensorProfile {
  std::string id;                  // "xs", "ls", "wr"
  SensorInfo info;                 // model, range (m/s²), noise density, bandwidth, rate
  double bias_sigma = 0.0;         // constant bias per axis, 1σ (m/s²), drawn once per seed
  double bias_walk = 0.0;          // bias random walk density, (m/s²)/√s
  double bias_instability = 0.0;   // first-order Gauss–Markov bias, 1σ (m/s²) …
  double bias_tau_s = 0.0;         // … with this correlation time
  double gyro_noise = 0.0;         // rad/s, 1σ per sample
  double mag_noise = 0.0;          // gauss, 1σ per sample
};

// "xs", "ls", "wr" (datasheet); "xs:paper-fit" etc. once fitted (issue 6).
Expected<SensorProfile> sensor_profile(std::string_view id);

// How the device represents acceleration: counts = round(b + K·R·f) clipped to [min, max] and
// rounded to a multiple of `step` (LSM303DLHC: 12 bits left-justified in 16 → step 16).
struct CountFormat {
  IntrinsicCalibration calibration;  // the device's (b, K, R); identity = SI with `resolution`
  double min = -32768.0;
  double max = 32767.0;
  double step = 1.0;
};

struct SimulatedSample {
  double t = 0.0;                // s since the simulation started (sample k at k/rate)
  Vec3 specific_force = Vec3::Zero();  // m/s², sensor frame: band-limited, noisy, biased, range-clipped
  Vec3 counts = Vec3::Zero();    // quantised device counts (CountFormat)
  Vec3 quantised = Vec3::Zero(); // counts converted back to m/s² with the same calibration
  bool clipped = false;          // range or count clipping on any axis
  Vec3 gyro = Vec3::Zero();      // rad/s, sensor frame
  Vec3 mag = Vec3::Zero();       // gauss, sensor frame
  Vec3 true_acc = Vec3::Zero();  // m/s², global frame motion acceleration (ground truth)
  Vec3 true_pos = Vec3::Zero();  // m, global frame (ground truth)
};

class SensorSimulator {
 public:
  // mounting: rotation sensor → global. The magnetic field is a fixed global vector (gauss).
  SensorSimulator(SensorProfile profile, Scenario scenario, const Mat3& mounting, std::uint64_t seed,
                  CountFormat format = {});
  SimulatedSample next();  // advances one sample at profile.info.rate_hz
  void set_rate(double rate_hz);  // devices can be reconfigured; the band limit stays
  const SensorProfile& profile() const { return profile_; }
  const Scenario& scenario() const { return scenario_; }
  static Vec3 magnetic_field();  // global frame, gauss

 private:
  SensorProfile profile_;
  Scenario scenario_;
  Mat3 mounting_;
  CountFormat format_;
  std::mt19937_64 rng_;
  double rate_ = 0.0;
  std::uint64_t index_ = 0;
  double t_ = 0.0;
  Vec3 bias_ = Vec3::Zero();
  Vec3 walk_ = Vec3::Zero();
  Vec3 markov_ = Vec3::Zero();
  Vec3 noise_state_ = Vec3::Zero();
  Vec3 signal_state_ = Vec3::Zero();
};

}  // namespace gaitd::core::sim
