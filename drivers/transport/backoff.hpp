#pragma once
// Reconnect back-off for a device that vanished or failed to start: the first retry after
// `initial_ns`, each further failure multiplies the delay by `factor` up to `max_ns`, and a success
// resets it. Time comes from an injected Clock (STYLE.md "Time is injected"), so the device manager's
// retry schedule is tested without sleeping.
//
// Optional jitter shortens each delay by a pseudo-random fraction in [0, jitter) drawn from a seeded
// generator: devices that vanish together (one hub unplugged) do not retry in lock-step, and the
// schedule is still reproducible from the seed. Jitter only ever shortens, so `max_ns` stays a bound.
#include <cstdint>

#include "core/clock.hpp"
#include "core/expected.hpp"

namespace gaitd::drivers {

class Backoff {
 public:
  struct Options {
    std::int64_t initial_ns = 500'000'000;  // 0.5 s
    double factor = 2.0;                    // >= 1
    std::int64_t max_ns = 30'000'000'000;   // 30 s, >= initial_ns
    double jitter = 0.0;                    // in [0, 1]; 0 = exact exponential schedule
    std::uint64_t seed = 0;                 // jitter generator seed
  };

  // kInvalidArgument (naming the field) for options outside the ranges above.
  static Expected<Backoff> create(const core::Clock& clock, Options options);
  static Expected<void> validate(const Options& options);

  // The clock is kept (it must outlive the Backoff).
  // Records a failed attempt and schedules the next one; returns the delay chosen.
  std::int64_t fail();
  // Records a success: the delay starts again from `initial_ns`, and an attempt is due at once.
  void succeed();

  // True when the next attempt is due (always true before the first failure).
  bool ready() const { return clock_->now_ns() >= next_attempt_ns_; }
  // Nanoseconds until the next attempt is due (0 if due).
  std::int64_t remaining_ns() const;
  std::int64_t next_attempt_ns() const { return next_attempt_ns_; }
  // Consecutive failures since the last success.
  std::uint32_t failures() const { return failures_; }
  // The delay the last fail() chose (0 before the first failure and after a success).
  std::int64_t last_delay_ns() const { return last_delay_ns_; }
  const Options& options() const { return options_; }

 private:
  Backoff(const core::Clock& clock, Options options);
  double next_unit();  // uniform in [0, 1), from the seeded generator

  const core::Clock* clock_;
  Options options_;
  double base_ns_ = 0.0;  // un-jittered delay of the next failure
  std::uint64_t rng_state_ = 0;
  std::uint32_t failures_ = 0;
  std::int64_t last_delay_ns_ = 0;
  std::int64_t next_attempt_ns_ = 0;
};

}  // namespace gaitd::drivers
