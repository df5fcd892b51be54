#pragma once
// Test links for the Shimmer3 driver tests. The driver ↔ emulator link itself is
// drivers::EmulatedTransport (virtual time under a ManualClock).
#include <algorithm>
#include <string>
#include <vector>

#include "core/clock.hpp"
#include "drivers/transport/transport.hpp"

namespace gaitd::drivers::shimmer3::testing {

// Forwards to another transport and keeps what the host wrote (to check the command sequence).
class RecordingTransport final : public Transport {
 public:
  explicit RecordingTransport(Transport& inner) : inner_(inner) {}
  Expected<std::size_t> read(std::span<std::uint8_t> buffer, std::int64_t timeout_ns) override {
    return inner_.read(buffer, timeout_ns);
  }
  Expected<void> write(std::span<const std::uint8_t> bytes) override {
    written_.insert(written_.end(), bytes.begin(), bytes.end());
    return inner_.write(bytes);
  }
  Expected<void> set_baud(std::uint32_t baud) override { return inner_.set_baud(baud); }
  void flush_input() override { inner_.flush_input(); }
  std::string describe() const override { return inner_.describe(); }
  const std::vector<std::uint8_t>& written() const { return written_; }

 private:
  Transport& inner_;
  std::vector<std::uint8_t> written_;
};

// Every byte each way, in the order the driver saw them, with the reads as they came.
class TapTransport final : public Transport {
 public:
  struct Chunk {
    bool in = true;
    std::vector<std::uint8_t> bytes;
  };
  explicit TapTransport(Transport& inner) : inner_(inner) {}
  Expected<std::size_t> read(std::span<std::uint8_t> buffer, std::int64_t timeout_ns) override {
    Expected<std::size_t> got = inner_.read(buffer, timeout_ns);
    if (got && *got > 0) chunks_.push_back({true, {buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(*got)}});
    return got;
  }
  Expected<void> write(std::span<const std::uint8_t> bytes) override {
    chunks_.push_back({false, {bytes.begin(), bytes.end()}});
    return inner_.write(bytes);
  }
  Expected<void> set_baud(std::uint32_t baud) override { return inner_.set_baud(baud); }
  void flush_input() override { inner_.flush_input(); }
  std::string describe() const override { return inner_.describe(); }
  const std::vector<Chunk>& chunks() const { return chunks_; }
  // Every byte read from the device, in order: what a capture of the link holds.
  std::vector<std::uint8_t> device_bytes() const {
    std::vector<std::uint8_t> out;
    for (const Chunk& c : chunks_)
      if (c.in) out.insert(out.end(), c.bytes.begin(), c.bytes.end());
    return out;
  }

 private:
  Transport& inner_;
  std::vector<Chunk> chunks_;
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
