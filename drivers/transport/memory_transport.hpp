#pragma once
// An in-memory, thread-safe, bounded byte pipe pair: what one end writes the other reads. For
// driver ↔ emulator tests without a pty, and for the capture replay source.
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>

#include "drivers/transport/transport.hpp"

namespace gaitd::drivers {

class MemoryTransport final : public Transport {
 public:
  // Two connected ends; each buffers at most `capacity` unread bytes (writes beyond fail with kBusy,
  // counted as a dropped write by the writer).
  static std::pair<std::unique_ptr<MemoryTransport>, std::unique_ptr<MemoryTransport>> pair(
      std::size_t capacity = 1 << 20);

  Expected<std::size_t> read(std::span<std::uint8_t> buffer, std::int64_t timeout_ns) override;
  Expected<void> write(std::span<const std::uint8_t> bytes) override;
  Expected<void> set_baud(std::uint32_t baud) override;
  void flush_input() override;
  std::string describe() const override { return name_; }

  // Closing either end makes reads on the other end fail with kClosed once drained.
  void close();
  std::uint32_t baud() const;

 private:
  struct Channel {
    std::mutex mutex;
    std::condition_variable readable;
    std::deque<std::uint8_t> bytes;
    std::size_t capacity = 0;
    bool closed = false;
  };
  MemoryTransport(std::shared_ptr<Channel> in, std::shared_ptr<Channel> out, std::string name);
  std::shared_ptr<Channel> in_;
  std::shared_ptr<Channel> out_;
  std::string name_;
  std::uint32_t baud_ = 115200;
};

}  // namespace gaitd::drivers
