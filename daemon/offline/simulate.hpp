#pragma once
// The one emulator → driver harness: a device family's emulator run in simulated time and driven by
// the family's real Driver (handshake, configuration, streaming) over an EmulatedTransport, every
// byte each way handed to the callbacks with its simulated host time. `gaitctl simulate --raw/--output`
// records what an emulated session put on the wire; the paper study (daemon/study/harness.hpp) runs
// its pipelines on the session's samples. Also here: the emulated devices of `--simulate`, which
// gaitd runs on ptys and `gaitctl simulate` records the same way.
#include <atomic>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "core/expected.hpp"
#include "drivers/device_config.hpp"
#include "drivers/emulator.hpp"
#include "drivers/session.hpp"

namespace gaitd::offline {

struct SimulateRequest {
  drivers::DeviceConfig device;      // driver, rate, sensors, range (port: for messages only)
  drivers::EmulatorConfig emulator;  // model, scenario, seed, faults
  double duration_s = 0.0;           // device time to simulate after streaming starts (0: one scenario period)
};

struct SimulateResult {
  std::uint64_t bytes_in = 0, bytes_out = 0, samples = 0;
  double device_seconds = 0.0;
  std::string device_id;
};

using ByteCallback = std::function<void(std::int64_t host_ns, std::span<const std::uint8_t> bytes)>;

// Errors: unknown driver or an emulator the family cannot make (kUnsupported), a handshake or stream
// failure (the driver's code; the message names the driver and the phase).
Expected<SimulateResult> simulate_session(const SimulateRequest& request, const ByteCallback& bytes_in,
                                          const ByteCallback& bytes_out);

// The same session with `sink` hearing the driver's streams, samples and device information as
// they are decoded. The session ends at duration_s of device time, or earlier when `stop` is set
// (a sink that fails sets it, and the caller reports its own error).
Expected<SimulateResult> simulate_session(const SimulateRequest& request, drivers::SessionSink& sink,
                                          std::atomic<bool>& stop, const ByteCallback& bytes_in = {},
                                          const ByteCallback& bytes_out = {});

// The devices `gaitd --simulate[=SCENARIO]` runs when the configuration has none: an emulated Xsens
// MTi (legacy MTData at 120 Hz, the paper's XS) and an emulated Shimmer3 (LN + WR accelerometers and
// magnetometer at 512 Hz), each on an `emulate:` port (drivers::parse_emulated_port reads it; gaitd
// runs each on its own pty).
std::vector<drivers::DeviceConfig> simulated_devices(const std::string& scenario);
// `walk` and `walk:…`: the built-in devices go on the walker's feet, in gait mode.
bool walk_scenario(const std::string& scenario);

}  // namespace gaitd::offline
