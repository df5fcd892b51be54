#pragma once
// Runs an Emulator as a device on the master side of a pty (or on one end of a MemoryTransport),
// on its own thread with a real (or injected) clock. The driver opens the slave path like a serial
// port. Disconnect faults close the pty (the slave sees EIO/hang-up) and, on reconnect, open a new
// pty whose path is reported by slave_path() (a symlink path is kept stable if one was requested).
#include <atomic>
#include <memory>
#include <string>
#include <thread>

#include "core/clock.hpp"
#include "drivers/emulator.hpp"
#include "drivers/transport/transport.hpp"

namespace gaitd::drivers {

class EmulatorHost {
 public:
  struct Options {
    std::string link_path;  // if set: a symlink to the current slave, kept across reconnects
  };
  // Starts the thread on a new pty. Fails if no pty can be created.
  static Expected<std::unique_ptr<EmulatorHost>> start_pty(std::unique_ptr<Emulator> emulator,
                                                            const core::Clock& clock, Options options);
  // Starts the thread on a given transport end (memory tests). Disconnect faults close it.
  static std::unique_ptr<EmulatorHost> start_on(std::unique_ptr<Emulator> emulator, std::unique_ptr<Transport> end,
                                                const core::Clock& clock);
  ~EmulatorHost();  // stops and joins the thread
  EmulatorHost(const EmulatorHost&) = delete;
  EmulatorHost& operator=(const EmulatorHost&) = delete;

  // The path a driver opens (the symlink if requested, else the current pty slave).
  std::string slave_path() const;
  // Bytes written to the host so far, and how many times the device (re)connected.
  std::uint64_t bytes_sent() const { return bytes_sent_.load(); }
  std::uint64_t connections() const { return connections_.load(); }
  void stop();

 private:
  EmulatorHost(std::unique_ptr<Emulator> emulator, const core::Clock& clock, Options options);
  void run();
  struct State;
  std::unique_ptr<State> state_;
  std::atomic<std::uint64_t> bytes_sent_{0};
  std::atomic<std::uint64_t> connections_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace gaitd::drivers
