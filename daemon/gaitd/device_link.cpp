#include "daemon/gaitd/device_link.hpp"

namespace gaitd::daemon {

DeviceLink::DeviceLink(std::unique_ptr<drivers::Transport> inner, std::uint16_t device, const core::Clock& clock,
                       CaptureTap* tap, ApplyCommand apply)
    : inner_(std::move(inner)), device_(device), clock_(clock), tap_(tap), apply_(std::move(apply)) {}

void DeviceLink::post(PendingCommand command) {
  std::lock_guard lock(mutex_);
  pending_.push_back(std::move(command));
  has_pending_.store(true, std::memory_order_release);
}

void DeviceLink::apply_pending() {
  std::vector<PendingCommand> commands;
  {
    std::lock_guard lock(mutex_);
    commands.swap(pending_);
    has_pending_.store(false, std::memory_order_release);
  }
  for (PendingCommand& c : commands) {
    c.command.host_ns = clock_.now_ns();
    if (tap_ != nullptr) tap_->command(device_, c.command.host_ns, c.command, c.streams, c.label);
    apply_(c);
  }
}

Expected<std::size_t> DeviceLink::read(std::span<std::uint8_t> buffer, std::int64_t timeout_ns) {
  // Commands go in before the next chunk, on this (the reading) thread: that is the order the
  // capture records and the order a replay applies.
  if (has_pending_.load(std::memory_order_acquire)) apply_pending();
  auto n = inner_->read(buffer, timeout_ns);
  if (n && *n > 0) {
    bytes_in_ += *n;
    if (tap_ != nullptr) tap_->bytes_in(device_, clock_.now_ns(), buffer.first(*n));
  }
  return n;
}

Expected<void> DeviceLink::write(std::span<const std::uint8_t> bytes) {
  if (tap_ != nullptr) tap_->bytes_out(device_, clock_.now_ns(), bytes);
  bytes_out_ += bytes.size();
  return inner_->write(bytes);
}

}  // namespace gaitd::daemon
