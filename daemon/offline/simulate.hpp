#pragma once
// Runs a device family's emulator in simulated time and drives it with the family's real Driver
// (handshake, configuration, streaming) over an EmulatedTransport; every byte each way is handed
// to the callbacks with its simulated host time. `gaitctl simulate --raw/--output` and the paper
// reproduction record what an emulated session put on the wire this way.
#include <cstdint>
#include <functional>
#include <span>
#include <string>

#include "core/expected.hpp"
#include "drivers/device_config.hpp"
#include "drivers/emulator.hpp"

namespace gaitd::offline {

struct SimulateRequest {
  drivers::DeviceConfig device;      // driver, rate, sensors, range (port is ignored)
  drivers::EmulatorConfig emulator;  // model, scenario, seed, faults
  double duration_s = 0.0;           // device time to simulate after streaming starts (0: one scenario period)
};

struct SimulateResult {
  std::uint64_t bytes_in = 0, bytes_out = 0, samples = 0;
  double device_seconds = 0.0;
  std::string device_id;
};

using ByteCallback = std::function<void(std::int64_t host_ns, std::span<const std::uint8_t> bytes)>;

// Errors: unknown driver, emulator model unavailable, handshake failure (message from the driver).
Expected<SimulateResult> simulate_session(const SimulateRequest& request, const ByteCallback& bytes_in,
                                          const ByteCallback& bytes_out);

}  // namespace gaitd::offline
