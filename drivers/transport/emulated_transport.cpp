#include "drivers/transport/emulated_transport.hpp"

#include <algorithm>

namespace gaitd::drivers {

EmulatedTransport::EmulatedTransport(std::unique_ptr<Emulator> emulator, core::ManualClock& clock, std::string name)
    : emulator_(std::move(emulator)), clock_(clock), name_(std::move(name)) {}

Expected<std::size_t> EmulatedTransport::read(std::span<std::uint8_t> buffer, std::int64_t timeout_ns) {
  const std::int64_t deadline = clock_.now_ns() + std::max<std::int64_t>(timeout_ns, 0);
  while (offset_ >= pending_.size()) {
    pending_.clear();
    offset_ = 0;
    const std::int64_t now = clock_.now_ns();
    if (!emulator_->connected(now)) return make_error(Errc::kClosed, name_ + ": device gone");
    emulator_->advance(now, pending_);
    if (!pending_.empty()) break;
    const std::int64_t next = emulator_->next_event_ns();
    if (next > deadline) {
      clock_.set(deadline);
      return std::size_t{0};
    }
    clock_.set(std::max(next, now + 1));  // always move forward: an emulator cannot stall time
  }
  const std::size_t n = std::min(buffer.size(), pending_.size() - offset_);
  std::copy_n(pending_.begin() + static_cast<std::ptrdiff_t>(offset_), n, buffer.begin());
  offset_ += n;
  return n;
}

Expected<void> EmulatedTransport::write(std::span<const std::uint8_t> bytes) {
  if (!emulator_->connected(clock_.now_ns())) return make_error(Errc::kClosed, name_ + ": device gone");
  emulator_->on_host_bytes(bytes, clock_.now_ns());
  return {};
}

Expected<void> EmulatedTransport::set_baud(std::uint32_t baud) {
  baud_ = baud;
  return {};
}

}  // namespace gaitd::drivers
