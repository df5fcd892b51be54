#include "drivers/transport/backoff.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace gaitd::drivers {

Expected<void> Backoff::validate(const Options& options) {
  if (options.initial_ns <= 0) {
    return make_error(Errc::kInvalidArgument,
                      "backoff: initial delay must be > 0 (got " + std::to_string(options.initial_ns) + " ns)");
  }
  if (!(options.factor >= 1.0) || !std::isfinite(options.factor)) {
    return make_error(Errc::kInvalidArgument,
                      "backoff: factor must be a finite number >= 1 (got " + std::to_string(options.factor) + ")");
  }
  if (options.max_ns < options.initial_ns) {
    return make_error(Errc::kInvalidArgument, "backoff: maximum delay must be >= the initial delay (got " +
                                                  std::to_string(options.max_ns) + " ns)");
  }
  if (!(options.jitter >= 0.0 && options.jitter <= 1.0)) {
    return make_error(Errc::kInvalidArgument,
                      "backoff: jitter must be in [0, 1] (got " + std::to_string(options.jitter) + ")");
  }
  return {};
}

Expected<Backoff> Backoff::create(const core::Clock& clock, Options options) {
  if (auto ok = validate(options); !ok) return ok.error();
  return Backoff(clock, options);
}

Backoff::Backoff(const core::Clock& clock, Options options)
    : clock_(&clock),
      options_(options),
      base_ns_(static_cast<double>(options.initial_ns)),
      rng_state_(options.seed),
      next_attempt_ns_(clock.now_ns()) {}

double Backoff::next_unit() {
  // splitmix64: tiny, statistically sound for this purpose, and identical on every platform, which
  // std::uniform_real_distribution is not.
  std::uint64_t z = (rng_state_ += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

std::int64_t Backoff::fail() {
  const double max_ns = static_cast<double>(options_.max_ns);
  double delay = std::min(base_ns_, max_ns);
  if (options_.jitter > 0.0) delay -= delay * options_.jitter * next_unit();
  // At least 1 ns, so a failure always moves the next attempt into the future.
  last_delay_ns_ = std::max<std::int64_t>(1, std::llround(delay));
  base_ns_ = std::min(base_ns_ * options_.factor, max_ns);
  ++failures_;
  next_attempt_ns_ = clock_->now_ns() + last_delay_ns_;
  return last_delay_ns_;
}

void Backoff::succeed() {
  failures_ = 0;
  last_delay_ns_ = 0;
  base_ns_ = static_cast<double>(options_.initial_ns);
  next_attempt_ns_ = clock_->now_ns();
}

std::int64_t Backoff::remaining_ns() const {
  return std::max<std::int64_t>(0, next_attempt_ns_ - clock_->now_ns());
}

}  // namespace gaitd::drivers
