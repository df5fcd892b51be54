// Reconnect back-off driven by a ManualClock: the schedule, the cap, the reset on success and the
// seeded jitter, all without sleeping.
#include <cmath>
#include <gtest/gtest.h>
#include <vector>

#include "core/clock.hpp"
#include "drivers/transport/backoff.hpp"

namespace gaitd::drivers {
namespace {

constexpr std::int64_t kMs = 1'000'000;

Backoff make(const core::Clock& clock, Backoff::Options options) {
  auto backoff = Backoff::create(clock, options);
  EXPECT_TRUE(backoff) << backoff.error().message;
  return std::move(*backoff);
}

TEST(Backoff, DoublesUpToTheCapAndGatesAttemptsOnTheClock) {
  core::ManualClock clock(5 * kMs);
  Backoff backoff = make(clock, {.initial_ns = 100 * kMs, .factor = 2.0, .max_ns = 1000 * kMs});
  EXPECT_TRUE(backoff.ready()) << "the first attempt is due at once";
  EXPECT_EQ(backoff.failures(), 0u);

  const std::vector<std::int64_t> expected = {100 * kMs, 200 * kMs, 400 * kMs, 800 * kMs, 1000 * kMs, 1000 * kMs};
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const std::int64_t before = clock.now_ns();
    EXPECT_EQ(backoff.fail(), expected[i]) << "failure " << i + 1;
    EXPECT_EQ(backoff.last_delay_ns(), expected[i]);
    EXPECT_EQ(backoff.failures(), i + 1);
    EXPECT_EQ(backoff.next_attempt_ns(), before + expected[i]);
    EXPECT_FALSE(backoff.ready());
    EXPECT_EQ(backoff.remaining_ns(), expected[i]);
    clock.advance(expected[i] - 1);
    EXPECT_FALSE(backoff.ready()) << "1 ns early";
    EXPECT_EQ(backoff.remaining_ns(), 1);
    clock.advance(1);
    EXPECT_TRUE(backoff.ready());
    EXPECT_EQ(backoff.remaining_ns(), 0);
  }
}

TEST(Backoff, SuccessResetsTheSchedule) {
  core::ManualClock clock;
  Backoff backoff = make(clock, {.initial_ns = 50 * kMs, .factor = 3.0, .max_ns = 10'000 * kMs});
  EXPECT_EQ(backoff.fail(), 50 * kMs);
  EXPECT_EQ(backoff.fail(), 150 * kMs);
  EXPECT_EQ(backoff.fail(), 450 * kMs);
  backoff.succeed();
  EXPECT_TRUE(backoff.ready()) << "after a success a new attempt is due at once";
  EXPECT_EQ(backoff.failures(), 0u);
  EXPECT_EQ(backoff.last_delay_ns(), 0);
  EXPECT_EQ(backoff.fail(), 50 * kMs);
  EXPECT_EQ(backoff.fail(), 150 * kMs);
}

TEST(Backoff, FactorOneIsAConstantDelay) {
  core::ManualClock clock;
  Backoff backoff = make(clock, {.initial_ns = 250 * kMs, .factor = 1.0, .max_ns = 250 * kMs});
  for (int i = 0; i < 5; ++i) EXPECT_EQ(backoff.fail(), 250 * kMs);
}

TEST(Backoff, HugeFactorSaturatesAtTheCapWithoutOverflow) {
  core::ManualClock clock;
  Backoff backoff = make(clock, {.initial_ns = 1 * kMs, .factor = 1e9, .max_ns = 30'000 * kMs});
  EXPECT_EQ(backoff.fail(), 1 * kMs);
  for (int i = 0; i < 200; ++i) EXPECT_EQ(backoff.fail(), 30'000 * kMs);
}

std::vector<std::int64_t> jittered(std::uint64_t seed, int count) {
  core::ManualClock clock;
  Backoff backoff =
      make(clock, {.initial_ns = 100 * kMs, .factor = 2.0, .max_ns = 1600 * kMs, .jitter = 0.5, .seed = seed});
  std::vector<std::int64_t> delays;
  for (int i = 0; i < count; ++i) delays.push_back(backoff.fail());
  return delays;
}

TEST(Backoff, JitterIsReproducibleFromTheSeedAndOnlyShortens) {
  const auto a = jittered(42, 12);
  const auto b = jittered(42, 12);
  const auto c = jittered(43, 12);
  EXPECT_EQ(a, b) << "same seed, same schedule";
  EXPECT_NE(a, c) << "another seed, another schedule";
  double base = 100.0 * kMs;
  bool any_shortened = false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double capped = std::min(base, 1600.0 * kMs);
    EXPECT_LE(a[i], std::llround(capped)) << "failure " << i + 1;
    EXPECT_GT(a[i], std::llround(capped * 0.5)) << "failure " << i + 1;
    any_shortened = any_shortened || a[i] < std::llround(capped);
    base *= 2.0;
  }
  EXPECT_TRUE(any_shortened);
}

TEST(Backoff, RejectsOptionsOutsideTheirRanges) {
  core::ManualClock clock;
  struct Case {
    Backoff::Options options;
    const char* field;
  };
  const Case cases[] = {
      {{.initial_ns = 0}, "initial"},   {{.initial_ns = -5}, "initial"},
      {{.factor = 0.5}, "factor"},      {{.factor = std::nan("")}, "factor"},
      {{.factor = HUGE_VAL}, "factor"}, {{.initial_ns = 10 * kMs, .max_ns = 5 * kMs}, "maximum"},
      {{.jitter = -0.1}, "jitter"},     {{.jitter = 1.5}, "jitter"},
  };
  for (const Case& c : cases) {
    auto backoff = Backoff::create(clock, c.options);
    ASSERT_FALSE(backoff);
    EXPECT_EQ(backoff.error().code, Errc::kInvalidArgument);
    EXPECT_NE(backoff.error().message.find(c.field), std::string::npos) << backoff.error().message;
  }
  EXPECT_TRUE(Backoff::validate({}));
}

}  // namespace
}  // namespace gaitd::drivers
