#pragma once
// A deterministic in-memory link between a driver and an emulator, on one thread with a
// ManualClock: a read that finds nothing moves simulated time to the emulator's next event (or to
// the read's timeout). Models a serial line's speed: when host and device baud rates differ, every
// byte crossing the line arrives garbled, as on a real UART (and a third of them not at all).
#include <algorithm>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "core/clock.hpp"
#include "drivers/emulator.hpp"
#include "drivers/transport/transport.hpp"

namespace gaitd::drivers::xsens::test {

class SimLink final : public Transport {
 public:
  SimLink(Emulator& emulator, core::ManualClock& clock, std::uint32_t device_baud = 115200)
      : emulator_(emulator), clock_(clock), device_baud_(device_baud) {}

  Expected<std::size_t> read(std::span<std::uint8_t> buffer, std::int64_t timeout_ns) override {
    const std::int64_t deadline = clock_.now_ns() + std::max<std::int64_t>(timeout_ns, 0);
    for (;;) {
      if (!emulator_.connected(clock_.now_ns())) return make_error(Errc::kClosed, "sim link: device unplugged");
      scratch_.clear();
      emulator_.advance(clock_.now_ns(), scratch_);
      deliver(scratch_);
      if (!inbox_.empty()) {
        const std::size_t n = std::min(buffer.size(), inbox_.size());
        std::copy_n(inbox_.begin(), n, buffer.begin());
        inbox_.erase(inbox_.begin(), inbox_.begin() + static_cast<std::ptrdiff_t>(n));
        bytes_read += n;
        return n;
      }
      const std::int64_t next = emulator_.next_event_ns();
      if (next >= deadline) {
        clock_.set(deadline);
        return std::size_t{0};
      }
      clock_.set(std::max(next, clock_.now_ns() + 1));
    }
  }
  Expected<void> write(std::span<const std::uint8_t> bytes) override {
    std::vector<std::uint8_t> sent(bytes.begin(), bytes.end());
    if (host_baud_ != device_baud_) sent = garble(sent);
    emulator_.on_host_bytes(sent, clock_.now_ns());
    bytes_written += bytes.size();
    return {};
  }
  Expected<void> set_baud(std::uint32_t baud) override {
    host_baud_ = baud;
    baud_changes.push_back(baud);
    return {};
  }
  void flush_input() override { inbox_.clear(); }
  std::string describe() const override { return "sim:xsens"; }

  std::vector<std::uint32_t> baud_changes;
  std::uint64_t bytes_read = 0;
  std::uint64_t bytes_written = 0;

 private:
  std::vector<std::uint8_t> garble(const std::vector<std::uint8_t>& in) {
    std::vector<std::uint8_t> out;
    for (std::uint8_t b : in)
      if (++garble_count_ % 3 != 0) out.push_back(static_cast<std::uint8_t>(b * 37 + 11));
    return out;
  }
  void deliver(const std::vector<std::uint8_t>& bytes) {
    if (host_baud_ != device_baud_) {
      const auto g = garble(bytes);
      inbox_.insert(inbox_.end(), g.begin(), g.end());
    } else {
      inbox_.insert(inbox_.end(), bytes.begin(), bytes.end());
    }
  }

  Emulator& emulator_;
  core::ManualClock& clock_;
  std::uint32_t device_baud_;
  std::uint32_t host_baud_ = 115200;
  std::uint64_t garble_count_ = 0;
  std::vector<std::uint8_t> scratch_;
  std::deque<std::uint8_t> inbox_;
};

// A port with nothing behind it (or something that only babbles): reads wait out their timeout on
// the manual clock, or return pseudo-random bytes.
class DeadLink final : public Transport {
 public:
  DeadLink(core::ManualClock& clock, bool garbage) : clock_(clock), garbage_(garbage) {}
  Expected<std::size_t> read(std::span<std::uint8_t> buffer, std::int64_t timeout_ns) override {
    if (!garbage_) {
      clock_.advance(std::max<std::int64_t>(timeout_ns, 1));
      return std::size_t{0};
    }
    clock_.advance(1'000'000);
    const std::size_t n = std::min<std::size_t>(buffer.size(), 64);
    for (std::size_t i = 0; i < n; ++i) {
      state_ = state_ * 6364136223846793005ull + 1442695040888963407ull;
      buffer[i] = static_cast<std::uint8_t>(state_ >> 56);
    }
    return n;
  }
  Expected<void> write(std::span<const std::uint8_t>) override { return {}; }
  Expected<void> set_baud(std::uint32_t) override { return {}; }
  void flush_input() override {}
  std::string describe() const override { return garbage_ ? "/dev/ttyUSB-babble" : "/dev/ttyUSB-silent"; }

 private:
  core::ManualClock& clock_;
  bool garbage_;
  std::uint64_t state_ = 0x1234;
};

}  // namespace gaitd::drivers::xsens::test
