#pragma once
// Runs every configured device on its own thread (DESIGN.md §2: one misbehaving device never stalls
// the others): resolve and open the port, run the driver's handshake, stream samples into the
// pipeline engine, and on loss tell the pipeline (device_lost), back off and reconnect. Emulated
// devices (`emulate:SCENARIO`) run the family's emulator on a pty and are driven through the very
// same driver code as hardware.
#include <atomic>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "core/clock.hpp"
#include "core/pipeline/engine.hpp"
#include "daemon/gaitd/device_link.hpp"
#include "drivers/device_config.hpp"
#include "drivers/emulator_host.hpp"
#include "drivers/registry.hpp"
#include "drivers/transport/backoff.hpp"
#include "proto/messages/state.hpp"

namespace gaitd::daemon {

enum class DeviceState : std::uint8_t { kConnected, kConfiguring, kStreaming, kLost, kReconnecting, kStopped };
const char* device_state_name(DeviceState state);

struct DeviceStatus {
  std::uint16_t index = 0;
  std::string name;  // configured name, else the device id once known, else "device<N>"
  std::string driver;
  std::string port;  // as configured
  std::string path;  // what was opened last ("/dev/pts/5", "usb:2639:0017:…")
  DeviceState state = DeviceState::kConnected;
  drivers::DeviceInfo info;
  drivers::DecodeStats stats;
  std::vector<std::string> streams;
  std::string last_error;        // why it was lost / is reconnecting (cleared when a port opens)
  std::int64_t retry_at_ns = 0;  // kReconnecting: when the next attempt starts (the manager's clock)
  std::uint64_t connects = 0;    // successful handshakes
  std::uint64_t bytes_in = 0, bytes_out = 0;
  std::uint64_t dropped_samples = 0;  // ring full
};

// Called from device threads; implementations must be thread-safe and quick.
class DeviceObserver {
 public:
  virtual ~DeviceObserver() = default;
  virtual void on_device_status(const DeviceStatus& status) = 0;
  virtual void on_stream_added(core::StreamId id, const core::StreamInfo& info) = 0;
  // A mark read from a replayed capture (live marks are published by the request that makes them).
  virtual void on_replayed_mark(const proto::MarkInfo& /*mark*/) {}
};

struct DeviceManagerOptions {
  std::string runtime_dir;  // emulator link paths live here
  // Between connection attempts (docs/devices/ports.md "Unplug and reconnect"): 0.25 s doubling to
  // 5 s, back to 0.25 s after a successful handshake. Short next to Backoff's own defaults: `auto` finds a
  // device plugged in at the next attempt, and a lab waits for it at the bench.
  drivers::Backoff::Options backoff{.initial_ns = 250'000'000, .factor = 2.0, .max_ns = 5'000'000'000};
};

class DeviceManager {
 public:
  DeviceManager(core::PipelineEngine& engine, DeviceObserver& observer, CaptureTap* tap, const core::Clock& clock,
                DeviceManagerOptions options);
  ~DeviceManager();
  DeviceManager(const DeviceManager&) = delete;
  DeviceManager& operator=(const DeviceManager&) = delete;

  // Validates the config (driver known, port syntax) and starts the device's thread.
  Expected<std::uint16_t> add(const drivers::DeviceConfig& config);
  // Commands for the streams `select` accepts, applied in-band by each device's thread at its next
  // chunk boundary. Returns the streams reached (devices not streaming are skipped).
  using StreamFilter = std::function<bool(std::string_view)>;
  std::vector<std::string> mark(const StreamFilter& select, std::uint32_t id, const std::string& label);
  std::vector<std::string> calibrate(const StreamFilter& select, bool ofi);
  // A recording started: every streaming stream reports its state into the capture (kSnapshot).
  std::vector<std::string> snapshot();
  std::vector<DeviceStatus> status() const;
  void stop();  // halts devices, joins threads

 private:
  struct Device;
  void run(Device& device);
  // port = "auto" (port_resolver.hpp): rescan and claim a candidate no other device holds.
  Expected<std::string> claim_auto_port(Device& device);
  void release_port(Device& device, bool failed_probe);
  std::vector<std::string> post(const StreamFilter& select, core::StreamCommand::Kind kind, std::uint32_t id,
                                const std::string& label);

  core::PipelineEngine& engine_;
  DeviceObserver& observer_;
  CaptureTap* tap_;
  const core::Clock& clock_;
  DeviceManagerOptions options_;
  mutable std::mutex mutex_;
  std::vector<std::unique_ptr<Device>> devices_;
  std::set<std::string> claimed_ports_;  // port = "auto": ports some device holds
  std::atomic<bool> stop_{false};
};

}  // namespace gaitd::daemon
