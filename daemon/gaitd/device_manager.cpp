#include "daemon/gaitd/device_manager.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <fcntl.h>
#include <filesystem>
#include <optional>
#include <sstream>
#include <sys/file.h>
#include <unistd.h>

#include "daemon/gaitd/logging.hpp"
#include "daemon/gaitd/port_resolver.hpp"
#include "daemon/offline/session_host.hpp"
#include "drivers/transport/port.hpp"
#include "drivers/transport/port_enumeration.hpp"

namespace gaitd::daemon {

const char* device_state_name(DeviceState state) {
  switch (state) {
    case DeviceState::kConnected:
      return "connected";
    case DeviceState::kConfiguring:
      return "configuring";
    case DeviceState::kStreaming:
      return "streaming";
    case DeviceState::kLost:
      return "lost";
    case DeviceState::kReconnecting:
      return "reconnecting";
    case DeviceState::kStopped:
      return "stopped";
  }
  return "unknown";
}

struct DeviceManager::Device final : drivers::SessionSink {
  DeviceManager* manager = nullptr;
  drivers::DeviceConfig config;
  const drivers::DriverFactory* factory = nullptr;
  std::uint16_t index = 0;
  std::thread thread;
  std::atomic<bool> stop{false};

  mutable std::mutex mutex;  // guards status, inputs_by_name, link
  std::condition_variable wake;
  DeviceStatus status;
  std::map<std::string, core::StreamInput*> inputs_by_name;
  DeviceLink* link = nullptr;

  // I/O thread only.
  std::vector<core::StreamInput*> local_inputs;
  std::unique_ptr<drivers::EmulatorHost> emulator;
  drivers::Driver* driver = nullptr;
  std::uint64_t samples_since_snapshot = 0;
  // port = "auto": the port this device holds now, and candidates whose handshake failed this round
  // (both guarded by the manager's mutex_, which also guards claimed_ports_).
  std::string claimed_port;
  std::set<std::string> auto_tried;

  // Identity (I/O thread): the id the first handshake reported (DeviceInfo::id). A later link must
  // report the same, or its port now belongs to another device. While a reconnect's handshake runs,
  // what its session announces is held until start() returns and the id is checked.
  std::string identity;
  bool verifying = false;
  std::vector<std::pair<std::size_t, core::StreamInfo>> held_streams;
  std::vector<core::RawSample> held_samples;  // at most kMaxHeldSamples, reserved once
  std::optional<drivers::DeviceInfo> held_info;
  static constexpr std::size_t kMaxHeldSamples = 1024;

  // Stream time across links (StreamTimeline): one per stream name, kept for the device's lifetime
  // (std::map: stable addresses); the current session's local streams point at theirs.
  std::map<std::string, offline::StreamTimeline> timelines;
  std::vector<offline::StreamTimeline*> local_timelines;
  std::vector<double> local_rates;
  // Counters of the links that ended, so STATS counts since start-up (guarded by mutex).
  drivers::DecodeStats ended_stats;
  std::uint64_t ended_bytes_in = 0, ended_bytes_out = 0;
  std::atomic<std::uint64_t> gap_lost{0};  // samples lost while the link was down

  void on_stream(std::size_t local, const core::StreamInfo& announced) override {
    if (verifying) {
      held_streams.emplace_back(local, announced);
      return;
    }
    const core::StreamInfo info = offline::with_device_name(announced, config.name);
    core::StreamInput* input = nullptr;
    {
      std::lock_guard lock(mutex);
      auto it = inputs_by_name.find(info.name);
      if (it != inputs_by_name.end()) input = it->second;
    }
    if (input == nullptr) {
      auto added = manager->engine_.add_stream(info);
      if (!added) {
        std::lock_guard lock(mutex);
        status.last_error = added.error().message;
        return;
      }
      input = *added;
      DeviceStatus copy;
      {
        std::lock_guard lock(mutex);
        inputs_by_name[info.name] = input;
        status.streams.push_back(info.name);
        copy = status;
      }
      manager->observer_.on_stream_added(input->id(), info);
      manager->observer_.on_device_status(copy);  // DEVICE watchers learn of the new stream
    }
    if (local_inputs.size() <= local) {
      local_inputs.resize(local + 1, nullptr);
      local_timelines.resize(local + 1, nullptr);
      local_rates.resize(local + 1, 0.0);
    }
    local_inputs[local] = input;
    local_timelines[local] = &timelines[info.name];
    local_rates[local] = info.accel.rate_hz;
  }

  void on_sample(const core::RawSample& sample) override {
    // The read's time as the capture has it (the driver reads its clock a moment later), so a
    // replay maps the sample to the same host time (link: this, the I/O thread, sets it). Stamped
    // before a reconnect's verification holds it: released later, it keeps the time it was read.
    core::RawSample stamped = sample;
    if (link != nullptr && link->last_read_ns() != 0) stamped.host_ns = link->last_read_ns();
    if (verifying) {
      if (held_samples.size() < kMaxHeldSamples) held_samples.push_back(stamped);  // else lost in the gap
      return;
    }
    deliver(stamped);
  }

  void deliver(const core::RawSample& sample) {
    if (sample.stream < local_inputs.size() && local_inputs[sample.stream] != nullptr) {
      core::RawSample placed = sample;
      const std::uint32_t lost = local_timelines[sample.stream]->place(placed, local_rates[sample.stream]);
      local_inputs[sample.stream]->push_sample(placed);
      if (lost > 0) {
        // Once per reconnect: STATS shows the gap at once, not 1024 samples later.
        gap_lost.fetch_add(lost, std::memory_order_relaxed);
        snapshot();
      }
    }
    // Counters for STATS: a short lock every 1024 samples, never per sample.
    if (++samples_since_snapshot >= 1024) {
      samples_since_snapshot = 0;
      snapshot();
    }
  }

  void on_device_info(const drivers::DeviceInfo& info) override {
    if (verifying) {
      held_info = info;
      return;
    }
    std::lock_guard lock(mutex);
    status.info = info;
    if (config.name.empty() && !info.id.empty()) status.name = info.id;
  }

  // A reconnect's handshake begins: hold what the session announces (identity above). Not for
  // port = "auto", which means any device of the family on whatever port it appears.
  void begin_verifying() {
    verifying = !identity.empty() && config.port != "auto";
    held_samples.reserve(kMaxHeldSamples);
  }
  // The device proved to be itself (or had no identity to check): what was held goes on, in order.
  void end_verifying(bool keep) {
    verifying = false;
    if (keep) {
      if (held_info) on_device_info(*held_info);
      for (const auto& [local, info] : held_streams) on_stream(local, info);
      for (const core::RawSample& sample : held_samples) deliver(sample);
    }
    held_info.reset();
    held_streams.clear();
    held_samples.clear();
  }

  // The link ends: its counters join those of the links before it.
  void end_link() {
    std::lock_guard lock(mutex);
    if (driver != nullptr) offline::add_stats(ended_stats, driver->session().stats());
    if (link != nullptr) {
      ended_bytes_in += link->bytes_in();
      ended_bytes_out += link->bytes_out();
    }
    driver = nullptr;
    link = nullptr;
  }

  void snapshot() {
    std::lock_guard lock(mutex);
    status.stats = ended_stats;
    if (driver != nullptr) offline::add_stats(status.stats, driver->session().stats());
    status.stats.lost_samples += gap_lost.load(std::memory_order_relaxed);
    status.bytes_in = ended_bytes_in + (link != nullptr ? link->bytes_in() : 0);
    status.bytes_out = ended_bytes_out + (link != nullptr ? link->bytes_out() : 0);
    std::uint64_t dropped = 0;
    for (const auto& [name, input] : inputs_by_name) dropped += input->dropped();
    status.dropped_samples = dropped;
  }
};

DeviceManager::DeviceManager(core::PipelineEngine& engine, DeviceObserver& observer, CaptureTap* tap,
                             const core::Clock& clock, DeviceManagerOptions options)
    : engine_(engine), observer_(observer), tap_(tap), clock_(clock), options_(std::move(options)) {}

DeviceManager::~DeviceManager() {
  stop();
}

Expected<std::uint16_t> DeviceManager::add(const drivers::DeviceConfig& config) {
  const drivers::DriverFactory* factory = drivers::find_driver(config.driver);
  if (factory == nullptr)
    return make_error(Errc::kInvalidArgument, "device.driver: unknown driver '" + config.driver + "'");
  if (auto valid = drivers::Backoff::validate(options_.backoff); !valid) return valid.error();
  const Expected<drivers::PortSpec> port = drivers::parse_port(config.port);
  if (!port) return make_error(Errc::kInvalidArgument, "device.port: " + port.error().message);
  if (port->kind == drivers::PortSpec::Kind::kEmulate) {
    if (auto emulated = drivers::parse_emulated_port(config.port); !emulated) return emulated.error();
  }
  std::lock_guard lock(mutex_);
  auto device = std::make_unique<Device>();
  device->manager = this;
  device->config = config;
  device->factory = factory;
  device->index = static_cast<std::uint16_t>(devices_.size());
  device->status.index = device->index;
  device->status.driver = config.driver;
  device->status.port = config.port;
  device->status.name = config.name.empty() ? "device" + std::to_string(device->index) : config.name;
  Device& ref = *device;
  devices_.push_back(std::move(device));
  ref.thread = std::thread([this, &ref] { run(ref); });
  return ref.index;
}

namespace {
Expected<std::unique_ptr<drivers::Transport>> open_path(const std::string& path, std::uint32_t baud) {
  auto opened = drivers::open_port(path, baud);
  if (!opened) return opened.error();
  return std::move(opened->transport);
}

// An advisory lock (flock) on a port's device node for as long as a link to it is open, so that two
// gaitd processes never share a port: a port path that now names another daemon's device (a pty
// number the kernel handed on, a /dev/ttyUSB0 re-enumerated) is refused before a byte is written to
// it. Taken on a descriptor of its own, opened without side effects (O_NONBLOCK, O_NOCTTY), before
// the transport opens the port.
class PortLock {
 public:
  PortLock() = default;
  PortLock(PortLock&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}
  PortLock& operator=(PortLock&& other) noexcept {
    std::swap(fd_, other.fd_);
    return *this;
  }
  ~PortLock() {
    if (fd_ >= 0) ::close(fd_);
  }
  // Fails only if someone else holds the port; a port that cannot be opened here is left to the
  // transport, whose error says why.
  static Expected<PortLock> take(const std::string& path) {
    PortLock lock;
    if (path.empty() || path.front() != '/') return lock;  // usb:…: libusb claims the interface
    lock.fd_ = ::open(path.c_str(), O_RDONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (lock.fd_ < 0) return lock;
    if (::flock(lock.fd_, LOCK_EX | LOCK_NB) != 0 && errno == EWOULDBLOCK)
      return make_error(Errc::kBusy, "port " + path + " is in use by another process (another gaitd?); not opening it");
    return lock;
  }

 private:
  int fd_ = -1;
};
}  // namespace

void DeviceManager::run(Device& device) {
  const auto log = component_logger(device.factory->logger);
  std::string logged_error;        // the last failure logged as a warning
  bool retry_unannounced = false;  // the next "reconnecting" line goes out at info
  const auto set_state = [&](DeviceState state, const std::string& error = {}, std::int64_t retry_in_ns = 0) {
    DeviceStatus copy;
    {
      std::lock_guard lock(device.mutex);
      device.status.state = state;
      if (!error.empty()) device.status.last_error = error;
      device.status.retry_at_ns = retry_in_ns > 0 ? clock_.now_ns() + retry_in_ns : 0;
      copy = device.status;
    }
    // Every change is in the log too: a device that cannot start must not be visible only to
    // clients. A retry that fails as the last one did is a debug line, so an absent device
    // (port = "auto", nothing plugged in) does not fill the journal.
    bool warned = false;
    if (state == DeviceState::kLost || (state == DeviceState::kReconnecting && copy.last_error != logged_error)) {
      log->warn("{}: {} ({}): {}", copy.name, state == DeviceState::kLost ? "lost" : "failed", copy.port,
                copy.last_error);
      logged_error = copy.last_error;
      warned = true;
    }
    if (state == DeviceState::kReconnecting) {
      log->log(warned || retry_unannounced ? spdlog::level::info : spdlog::level::debug, "{}: reconnecting in {:.2f} s",
               copy.name, static_cast<double>(retry_in_ns) * 1e-9);
      retry_unannounced = false;
    } else if (state == DeviceState::kStreaming) {
      log->info("{}: streaming on {}", copy.name, copy.path);
      logged_error.clear();
    } else if (state != DeviceState::kLost) {
      log->debug("{}: {}", copy.name, device_state_name(state));
    }
    if (state == DeviceState::kLost) retry_unannounced = true;
    observer_.on_device_status(copy);
  };
  const auto wait_for = [&](std::int64_t ns) {
    std::unique_lock lock(device.mutex);
    device.wake.wait_for(lock, std::chrono::nanoseconds(ns), [&] { return device.stop.load(); });
  };
  const auto apply = [&device](const PendingCommand& pending) {
    std::lock_guard lock(device.mutex);
    for (const std::string& name : pending.streams) {
      auto it = device.inputs_by_name.find(name);
      if (it != device.inputs_by_name.end()) it->second->push_command(pending.command);
    }
  };

  // The options were checked by add(), so create() cannot fail here.
  drivers::Backoff backoff = *drivers::Backoff::create(clock_, options_.backoff);
  // A failure: `lost` once when a working (or first) attempt fails, then `reconnecting` with the
  // wait before the next attempt, so watchers see why and when (PROTOCOL.md DEVICE).
  bool failing = false;
  const auto fail_and_wait = [&](const std::string& why) {
    if (!failing) set_state(DeviceState::kLost, why);
    failing = true;
    const std::int64_t delay = backoff.fail();
    set_state(DeviceState::kReconnecting, why, delay);
    wait_for(delay);
  };
  while (!device.stop.load()) {
    // Resolve the port.
    std::string path = device.config.port;
    const drivers::PortSpec::Kind kind = drivers::parse_port(path)->kind;  // add() checked it
    if (kind == drivers::PortSpec::Kind::kEmulate) {
      if (!device.emulator) {
        auto emulator = drivers::make_port_emulator(*device.factory, path);
        if (!emulator) {
          set_state(DeviceState::kStopped, emulator.error().message);
          return;
        }
        drivers::EmulatorHost::Options host_options;
        if (auto parsed = drivers::parse_emulated_port(path)) host_options.clock = parsed->clock;
        if (!options_.runtime_dir.empty())
          host_options.link_path = options_.runtime_dir + "/emulated-" + std::to_string(device.index);
        auto host = drivers::EmulatorHost::start_pty(std::move(*emulator), clock_, host_options);
        if (!host) {
          set_state(DeviceState::kStopped, "emulator: " + host.error().message);
          return;
        }
        device.emulator = std::move(*host);
      }
      path = device.emulator->slave_path();
    } else if (kind == drivers::PortSpec::Kind::kAuto) {
      auto picked = claim_auto_port(device);
      if (!picked) {
        fail_and_wait(picked.error().message);
        continue;
      }
      path = *picked;
    }
    auto port_lock = PortLock::take(path);
    if (!port_lock) {
      release_port(device, true);
      fail_and_wait(port_lock.error().message);
      continue;
    }
    auto transport = open_path(path, device.config.baud);
    if (!transport) {
      release_port(device, true);
      fail_and_wait(transport.error().message);
      continue;
    }
    // A reconnect is checked before anything of it counts: its handshake is kept from the capture and
    // the pipeline until the device has said who it is.
    device.begin_verifying();
    if (tap_ != nullptr && !device.verifying) tap_->link_opened(device.index);
    DeviceLink link(std::move(*transport), device.index, clock_, tap_, apply);
    if (device.verifying) link.hold_tap();
    auto driver = device.factory->make_driver(device.config, device, clock_);
    {
      std::lock_guard lock(device.mutex);
      device.status.path = path;
      device.status.last_error.clear();
      device.link = &link;
    }
    set_state(DeviceState::kConnected);
    device.driver = driver.get();
    device.local_inputs.clear();
    device.local_timelines.clear();
    device.local_rates.clear();
    // A new session: its device clock starts again, the streams' time goes on (StreamTimeline).
    for (auto& [name, timeline] : device.timelines) timeline.restart();
    set_state(DeviceState::kConfiguring);
    auto started = driver->start(link);
    const std::string reported = driver->session().device().id;
    if (device.verifying) {
      if (!reported.empty() && reported != device.identity) {
        // Not this device: nothing of the link is recorded or reaches the pipeline. It is left idle
        // (what halt() writes is still held, so forgotten with the rest).
        device.driver = nullptr;
        driver->halt(link);
        link.release_tap(false);
        device.end_verifying(false);
        {
          std::lock_guard lock(device.mutex);
          device.link = nullptr;
        }
        release_port(device, true);
        fail_and_wait("port " + path + " now answers as " + reported + ", not " + device.identity +
                      ": another device, not taken as this one");
        continue;
      }
      if (tap_ != nullptr) tap_->link_opened(device.index);
      link.release_tap(true);
      device.end_verifying(true);
    }
    if (started && device.identity.empty()) device.identity = reported;
    if (started) {
      {
        std::lock_guard lock(device.mutex);
        ++device.status.connects;
      }
      backoff.succeed();
      failing = false;
      if (tap_ != nullptr) tap_->link_streaming(device.index);
      set_state(DeviceState::kStreaming);
      // Streaming: read a few frames per wake-up, except while one of this device's streams may
      // be about to close a segment (the handshake above ran unpaced: it waits on replies).
      link.set_pacing(static_cast<std::int64_t>(device.config.read_pacing_ms * 1e6), [&device] {
        return std::any_of(device.local_inputs.begin(), device.local_inputs.end(),
                           [](const core::StreamInput* in) { return in != nullptr && in->closing_soon(); });
      });
      auto streamed = driver->stream(link, device.stop);
      if (device.stop.load()) driver->halt(link);
      if (!streamed) started = streamed.error();
    }
    device.snapshot();
    device.end_link();
    // Whatever ended the link, the open segments of this device's streams must be closed now,
    // in-band (the capture records it too, so a replay closes them at the same sample).
    PendingCommand lost;
    lost.command.kind = core::StreamCommand::Kind::kDeviceLost;
    lost.command.host_ns = clock_.now_ns();
    {
      std::lock_guard lock(device.mutex);
      lost.streams = device.status.streams;
    }
    if (tap_ != nullptr)
      tap_->command(device.index, lost.command.host_ns, lost.command, lost.streams,
                    device.stop.load() ? "stopped" : "device lost");
    apply(lost);
    // A port whose handshake failed is not this device: try the other candidates first.
    release_port(device, !started);
    if (device.stop.load()) break;
    fail_and_wait(started ? std::string("link ended") : started.error().message);
  }
  set_state(DeviceState::kStopped);
}

Expected<std::string> DeviceManager::claim_auto_port(Device& device) {
  const drivers::PortListing listing = drivers::list_ports(&drivers::claims_native_usb);
  std::lock_guard lock(mutex_);
  std::vector<std::string> candidates = auto_port_candidates(listing, *device.factory, claimed_ports_);
  std::erase_if(candidates, [&](const std::string& port) { return device.auto_tried.contains(port); });
  if (candidates.empty() && !device.auto_tried.empty()) {
    device.auto_tried.clear();  // every candidate failed once: start a new round
    candidates = auto_port_candidates(listing, *device.factory, claimed_ports_);
  }
  if (candidates.empty()) {
    std::string why = "port auto: no free " + device.config.driver + " port among " +
                      std::to_string(listing.ports.size()) + " ports found; rescanning";
    for (const std::string& warning : listing.warnings) why += " (" + warning + ")";
    return make_error(Errc::kNotFound, why);
  }
  device.claimed_port = candidates.front();
  claimed_ports_.insert(device.claimed_port);
  return device.claimed_port;
}

void DeviceManager::release_port(Device& device, bool failed_probe) {
  if (device.claimed_port.empty()) return;
  std::lock_guard lock(mutex_);
  if (failed_probe) device.auto_tried.insert(device.claimed_port);
  claimed_ports_.erase(device.claimed_port);
  device.claimed_port.clear();
}

std::vector<std::string> DeviceManager::post(const StreamFilter& select, core::StreamCommand::Kind kind,
                                             std::uint32_t id, const std::string& label) {
  std::lock_guard lock(mutex_);
  std::vector<std::string> reached;
  for (auto& device : devices_) {
    PendingCommand pending;
    pending.command.kind = kind;
    pending.command.id = id;
    pending.label = label;
    std::lock_guard device_lock(device->mutex);
    for (const std::string& name : device->status.streams)
      if (select(name)) pending.streams.push_back(name);
    if (pending.streams.empty() || device->link == nullptr) continue;
    reached.insert(reached.end(), pending.streams.begin(), pending.streams.end());
    device->link->post(std::move(pending));
  }
  return reached;
}

std::vector<std::string> DeviceManager::mark(const StreamFilter& select, std::uint32_t id, const std::string& label) {
  return post(select, core::StreamCommand::Kind::kMark, id, label);
}

std::vector<std::string> DeviceManager::calibrate(const StreamFilter& select, bool ofi) {
  return post(select, ofi ? core::StreamCommand::Kind::kCalibrateOfi : core::StreamCommand::Kind::kCalibrate, 0, {});
}

std::vector<std::string> DeviceManager::snapshot() {
  return post([](std::string_view) { return true; }, core::StreamCommand::Kind::kSnapshot, 0, {});
}

std::vector<DeviceStatus> DeviceManager::status() const {
  std::lock_guard lock(mutex_);
  std::vector<DeviceStatus> out;
  for (const auto& device : devices_) {
    std::lock_guard device_lock(device->mutex);
    out.push_back(device->status);
  }
  return out;
}

void DeviceManager::stop() {
  stop_.store(true);
  std::vector<Device*> devices;
  {
    std::lock_guard lock(mutex_);
    for (auto& d : devices_) devices.push_back(d.get());
  }
  for (Device* d : devices) {
    {
      std::lock_guard lock(d->mutex);
      d->stop.store(true);
    }
    d->wake.notify_all();
  }
  for (Device* d : devices)
    if (d->thread.joinable()) d->thread.join();
  for (Device* d : devices) d->emulator.reset();
}

}  // namespace gaitd::daemon
