// DeviceLink's read pacing: paced, reads that bring bytes are at least the interval apart and lose
// nothing; hurried (or unpaced), bytes are read as they arrive.
#include "daemon/gaitd/device_link.hpp"

#include <atomic>
#include <chrono>
#include <gtest/gtest.h>
#include <thread>
#include <vector>

#include "core/clock.hpp"
#include "drivers/transport/memory_transport.hpp"

namespace gaitd::daemon {
namespace {

struct LinkRun {
  std::vector<std::uint8_t> bytes;
  std::vector<std::int64_t> read_ns;  // when each read that brought bytes returned
};

// A device end that writes one byte every millisecond for `count` ms; the link reads it all.
LinkRun stream_through(std::int64_t pacing_ns, bool hurry, int count) {
  auto [device, host] = drivers::MemoryTransport::pair();
  const core::Clock& clock = core::SteadyClock::instance();
  DeviceLink link(std::move(host), 0, clock, nullptr, [](const PendingCommand&) {});
  link.set_pacing(pacing_ns, [hurry] { return hurry; });
  std::thread writer([&device = *device, count] {
    for (int i = 0; i < count; ++i) {
      const std::uint8_t b = static_cast<std::uint8_t>(i);
      EXPECT_TRUE(device.write({&b, 1}));
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  LinkRun run;
  std::vector<std::uint8_t> buffer(4096);
  while (run.bytes.size() < static_cast<std::size_t>(count)) {
    auto n = link.read(buffer, 500'000'000);
    if (!n) {
      ADD_FAILURE() << n.error().message;
      break;
    }
    if (*n == 0) {
      ADD_FAILURE() << "no byte for 0.5 s";
      break;
    }
    run.read_ns.push_back(clock.now_ns());
    run.bytes.insert(run.bytes.end(), buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(*n));
  }
  writer.join();
  return run;
}

void expect_all_in_order(const LinkRun& run, int count) {
  ASSERT_EQ(run.bytes.size(), static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) ASSERT_EQ(run.bytes[static_cast<std::size_t>(i)], static_cast<std::uint8_t>(i));
}

TEST(DeviceLink, PacedReadsAreAnIntervalApartAndLoseNothing) {
  constexpr std::int64_t kInterval = 20'000'000;
  const LinkRun run = stream_through(kInterval, false, 300);
  expect_all_in_order(run, 300);
  for (std::size_t i = 1; i < run.read_ns.size(); ++i)
    EXPECT_GE(run.read_ns[i] - run.read_ns[i - 1], kInterval - 100'000) << "read " << i;
}

TEST(DeviceLink, HurriedOrUnpacedReadsTakeBytesAsTheyArrive) {
  constexpr std::int64_t kInterval = 20'000'000;
  const LinkRun paced = stream_through(kInterval, false, 200);
  const LinkRun hurried = stream_through(kInterval, true, 200);
  const LinkRun unpaced = stream_through(0, false, 200);
  expect_all_in_order(hurried, 200);
  expect_all_in_order(unpaced, 200);
  // A byte a millisecond read as it comes: many more reads than one per interval.
  EXPECT_GT(hurried.read_ns.size(), 2 * paced.read_ns.size());
  EXPECT_GT(unpaced.read_ns.size(), 2 * paced.read_ns.size());
}

}  // namespace
}  // namespace gaitd::daemon
