#pragma once
// A Transport straight onto an Emulator in simulated time: reads advance a ManualClock to the
// emulator's next event (or to the read's timeout), writes are delivered at the current simulated
// time. The real Driver runs its real handshake against the real emulator, deterministically and as
// fast as the CPU allows — `gaitctl simulate`, the paper reproduction and driver tests use it.
#include <memory>
#include <vector>

#include "core/clock.hpp"
#include "drivers/emulator.hpp"
#include "drivers/transport/transport.hpp"

namespace gaitd::drivers {

class EmulatedTransport final : public Transport {
 public:
  // The clock is shared with the Driver (its timeouts then run in simulated time); kept by reference.
  EmulatedTransport(std::unique_ptr<Emulator> emulator, core::ManualClock& clock, std::string name = "emulated");

  Expected<std::size_t> read(std::span<std::uint8_t> buffer, std::int64_t timeout_ns) override;
  Expected<void> write(std::span<const std::uint8_t> bytes) override;
  Expected<void> set_baud(std::uint32_t baud) override;
  void flush_input() override { pending_.clear(); offset_ = 0; }
  std::string describe() const override { return name_; }

  Emulator& emulator() { return *emulator_; }
  std::uint32_t baud() const { return baud_; }

 private:
  std::unique_ptr<Emulator> emulator_;
  core::ManualClock& clock_;
  std::string name_;
  std::vector<std::uint8_t> pending_;
  std::size_t offset_ = 0;
  std::uint32_t baud_ = 115200;
};

}  // namespace gaitd::drivers
