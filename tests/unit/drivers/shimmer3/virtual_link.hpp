#pragma once
// A Transport that connects a driver to an Emulator in the same thread under a ManualClock, so
// the whole connect-and-stream exchange runs in virtual time (chrony-style simulation): a read
// with a timeout moves the clock to the emulator's next event or to the end of the timeout.
// Both ends are the real components; only time is simulated.
#include <algorithm>
#include <string>
#include <vector>

#include "core/clock.hpp"
#include "drivers/emulator.hpp"
#include "drivers/transport/transport.hpp"

namespace gaitd::drivers::shimmer3::testing {

class VirtualLink final : public Transport {
 public:
  VirtualLink(Emulator& emulator, core::ManualClock& clock, std::string name = "virtual:/dev/rfcomm7")
      : emulator_(emulator), clock_(clock), name_(std::move(name)) {}

  Expected<std::size_t> read(std::span<std::uint8_t> buffer, std::int64_t timeout_ns) override {
    const std::int64_t target = clock_.now_ns() + std::max<std::int64_t>(timeout_ns, 0);
    while (pending_.empty()) {
      if (!emulator_.connected(clock_.now_ns())) return make_error(Errc::kClosed, name_ + ": device gone");
      const std::int64_t next = emulator_.next_event_ns();
      if (next > target) {
        clock_.set(target);
        if (!emulator_.connected(target)) return make_error(Errc::kClosed, name_ + ": device gone");
        return std::size_t{0};
      }
      clock_.set(std::max(clock_.now_ns(), next));
      emulator_.advance(clock_.now_ns(), pending_);
    }
    const std::size_t n = std::min(buffer.size(), pending_.size());
    std::copy_n(pending_.begin(), n, buffer.begin());
    pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(n));
    bytes_read_ += n;
    return n;
  }
  Expected<void> write(std::span<const std::uint8_t> bytes) override {
    if (!emulator_.connected(clock_.now_ns())) return make_error(Errc::kClosed, name_ + ": device gone");
    written_.insert(written_.end(), bytes.begin(), bytes.end());
    emulator_.on_host_bytes(bytes, clock_.now_ns());
    return {};
  }
  Expected<void> set_baud(std::uint32_t) override { return {}; }
  void flush_input() override { pending_.clear(); }
  std::string describe() const override { return name_; }

  const std::vector<std::uint8_t>& written() const { return written_; }
  std::uint64_t bytes_read() const { return bytes_read_; }

 private:
  Emulator& emulator_;
  core::ManualClock& clock_;
  std::string name_;
  std::vector<std::uint8_t> pending_;
  std::vector<std::uint8_t> written_;
  std::uint64_t bytes_read_ = 0;
};

// A port with nothing behind it (device off, wrong rfcomm binding): reads time out in virtual time.
class SilentLink final : public Transport {
 public:
  SilentLink(core::ManualClock& clock, std::string name) : clock_(clock), name_(std::move(name)) {}
  Expected<std::size_t> read(std::span<std::uint8_t>, std::int64_t timeout_ns) override {
    clock_.advance(std::max<std::int64_t>(timeout_ns, 0));
    return std::size_t{0};
  }
  Expected<void> write(std::span<const std::uint8_t>) override { return {}; }
  Expected<void> set_baud(std::uint32_t) override { return {}; }
  void flush_input() override {}
  std::string describe() const override { return name_; }

 private:
  core::ManualClock& clock_;
  std::string name_;
};

}  // namespace gaitd::drivers::shimmer3::testing
