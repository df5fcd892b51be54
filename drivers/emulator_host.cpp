#include "drivers/emulator_host.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <vector>

#include "drivers/transport/pty_transport.hpp"

namespace gaitd::drivers {

// What the host thread owns. The link is either a pty (master + slave keepalive) or a given transport.
struct EmulatorHost::State {
  std::unique_ptr<Emulator> emulator;
  const core::Clock* clock = nullptr;
  Options options;
  bool use_pty = true;
  std::unique_ptr<Transport> link;       // pty master, or the memory end
  PtyTransport* master = nullptr;        // link as a pty master (partial, non-blocking writes)
  std::unique_ptr<Transport> keepalive;  // pty slave kept open
  mutable std::mutex path_mutex;
  std::string slave_path;
  std::vector<std::uint8_t> pending;     // bytes the host could not write yet (bounded)
  std::uint64_t dropped = 0;             // bytes a non-reading host lost (as a real UART would)
};

namespace {
constexpr std::size_t kMaxPending = 64 * 1024;
constexpr std::int64_t kMaxWaitNs = 5'000'000;  // wake at least every 5 ms to follow faults and stop

// Points link_path at target atomically (a stable device name across reconnects, like a udev symlink).
void update_link(const std::string& link_path, const std::string& target) {
  if (link_path.empty()) return;
  const std::string tmp = link_path + ".tmp";
  std::error_code ec;
  std::filesystem::remove(tmp, ec);
  std::filesystem::create_symlink(target, tmp, ec);
  if (!ec) std::filesystem::rename(tmp, link_path, ec);
}
}  // namespace

EmulatorHost::EmulatorHost(std::unique_ptr<Emulator> emulator, const core::Clock& clock, Options options)
    : state_(std::make_unique<State>()) {
  state_->emulator = std::move(emulator);
  state_->clock = &clock;
  state_->options = std::move(options);
}

Expected<std::unique_ptr<EmulatorHost>> EmulatorHost::start_pty(std::unique_ptr<Emulator> emulator,
                                                                 const core::Clock& clock, Options options) {
  std::unique_ptr<EmulatorHost> host(new EmulatorHost(std::move(emulator), clock, std::move(options)));
  auto pair = open_pty_pair();
  if (!pair) return pair.error();
  host->state_->use_pty = true;
  host->state_->master = pair->master.get();
  host->state_->link = std::move(pair->master);
  host->state_->keepalive = std::move(pair->slave_keepalive);
  host->state_->slave_path = pair->slave_path;
  update_link(host->state_->options.link_path, pair->slave_path);
  host->connections_ = 1;
  host->thread_ = std::thread([h = host.get()] { h->run(); });
  return host;
}

std::unique_ptr<EmulatorHost> EmulatorHost::start_on(std::unique_ptr<Emulator> emulator,
                                                     std::unique_ptr<Transport> end, const core::Clock& clock) {
  std::unique_ptr<EmulatorHost> host(new EmulatorHost(std::move(emulator), clock, Options{}));
  host->state_->use_pty = false;
  host->state_->slave_path = end->describe();
  host->state_->link = std::move(end);
  host->connections_ = 1;
  host->thread_ = std::thread([h = host.get()] { h->run(); });
  return host;
}

EmulatorHost::~EmulatorHost() { stop(); }

void EmulatorHost::stop() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
}

std::string EmulatorHost::slave_path() const {
  if (!state_->options.link_path.empty()) return state_->options.link_path;
  std::lock_guard lock(state_->path_mutex);
  return state_->slave_path;
}

void EmulatorHost::run() {
  State& s = *state_;
  std::array<std::uint8_t, 4096> buffer{};
  std::vector<std::uint8_t> out;
  out.reserve(8192);
  while (!stop_.load()) {
    const std::int64_t now = s.clock->now_ns();
    const bool want_connected = s.emulator->connected(now);
    if (!want_connected && s.link) {
      // The device vanishes: the driver's reads fail as on an unplugged adapter.
      s.link.reset();
      s.master = nullptr;
      s.keepalive.reset();
      s.pending.clear();
    } else if (want_connected && !s.link) {
      if (!s.use_pty) break;  // a memory link cannot be re-plugged
      auto pair = open_pty_pair();
      if (pair) {
        s.master = pair->master.get();
        s.link = std::move(pair->master);
        s.keepalive = std::move(pair->slave_keepalive);
        {
          std::lock_guard lock(s.path_mutex);
          s.slave_path = pair->slave_path;
        }
        update_link(s.options.link_path, pair->slave_path);
        connections_.fetch_add(1);
      }
    }
    if (!s.link) {
      std::this_thread::sleep_for(std::chrono::nanoseconds(kMaxWaitNs));
      continue;
    }

    out.clear();
    s.emulator->advance(now, out);
    if (!out.empty()) {
      s.pending.insert(s.pending.end(), out.begin(), out.end());
      if (s.pending.size() > kMaxPending) {
        const std::size_t excess = s.pending.size() - kMaxPending;
        s.pending.erase(s.pending.begin(), s.pending.begin() + static_cast<std::ptrdiff_t>(excess));
        s.dropped += excess;
      }
    }
    if (!s.pending.empty()) {
      // A device never waits for the host: write what the line takes, keep the rest (bounded above).
      std::size_t written = 0;
      if (s.master != nullptr) {
        if (auto n = s.master->write_some(s.pending)) written = *n;
      } else if (s.link->write(s.pending)) {
        written = s.pending.size();
      }
      bytes_sent_.fetch_add(written);
      s.pending.erase(s.pending.begin(), s.pending.begin() + static_cast<std::ptrdiff_t>(written));
    }

    const std::int64_t next = s.emulator->next_event_ns();
    const std::int64_t wait = std::clamp<std::int64_t>(next == kNever ? kMaxWaitNs : next - s.clock->now_ns(), 0,
                                                       kMaxWaitNs);
    auto got = s.link->read(buffer, wait);
    if (got && *got > 0) {
      s.emulator->on_host_bytes(std::span(buffer.data(), *got), s.clock->now_ns());
    } else if (!got && got.error().code == Errc::kClosed && !s.use_pty) {
      break;
    }
  }
}

}  // namespace gaitd::drivers
