#include "drivers/transport/memory_transport.hpp"

#include <algorithm>
#include <chrono>

namespace gaitd::drivers {

std::pair<std::unique_ptr<MemoryTransport>, std::unique_ptr<MemoryTransport>> MemoryTransport::pair(
    std::size_t capacity) {
  auto a_to_b = std::make_shared<Channel>();
  auto b_to_a = std::make_shared<Channel>();
  a_to_b->capacity = capacity;
  b_to_a->capacity = capacity;
  std::unique_ptr<MemoryTransport> a(new MemoryTransport(b_to_a, a_to_b, "memory:a"));
  std::unique_ptr<MemoryTransport> b(new MemoryTransport(a_to_b, b_to_a, "memory:b"));
  return {std::move(a), std::move(b)};
}

MemoryTransport::MemoryTransport(std::shared_ptr<Channel> in, std::shared_ptr<Channel> out, std::string name)
    : in_(std::move(in)), out_(std::move(out)), name_(std::move(name)) {}

Expected<std::size_t> MemoryTransport::read(std::span<std::uint8_t> buffer, std::int64_t timeout_ns) {
  std::unique_lock lock(in_->mutex);
  const auto ready = [&] { return !in_->bytes.empty() || in_->closed; };
  if (!ready()) in_->readable.wait_for(lock, std::chrono::nanoseconds(std::max<std::int64_t>(timeout_ns, 0)), ready);
  if (in_->bytes.empty()) {
    if (in_->closed) return make_error(Errc::kClosed, name_ + ": the other end closed");
    return std::size_t{0};
  }
  const std::size_t n = std::min(buffer.size(), in_->bytes.size());
  std::copy_n(in_->bytes.begin(), n, buffer.begin());
  in_->bytes.erase(in_->bytes.begin(), in_->bytes.begin() + static_cast<std::ptrdiff_t>(n));
  return n;
}

Expected<void> MemoryTransport::write(std::span<const std::uint8_t> bytes) {
  {
    std::lock_guard lock(out_->mutex);
    if (out_->closed) return make_error(Errc::kClosed, name_ + ": closed");
    if (out_->bytes.size() + bytes.size() > out_->capacity)
      return make_error(Errc::kBusy, name_ + ": peer is not reading (buffer full)");
    out_->bytes.insert(out_->bytes.end(), bytes.begin(), bytes.end());
  }
  out_->readable.notify_all();
  return {};
}

Expected<void> MemoryTransport::set_baud(std::uint32_t baud) {
  baud_ = baud;
  return {};
}

std::uint32_t MemoryTransport::baud() const { return baud_; }

void MemoryTransport::flush_input() {
  std::lock_guard lock(in_->mutex);
  in_->bytes.clear();
}

void MemoryTransport::close() {
  for (const auto& channel : {in_, out_}) {
    {
      std::lock_guard lock(channel->mutex);
      channel->closed = true;
    }
    channel->readable.notify_all();
  }
}

}  // namespace gaitd::drivers
