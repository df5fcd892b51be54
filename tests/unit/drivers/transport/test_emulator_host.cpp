// EmulatorHost with a minimal scripted Emulator: a test of the host (threading, pty plumbing,
// disconnect/reconnect, stable link path), not of any device.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <filesystem>
#include <thread>

#include "drivers/emulator_host.hpp"
#include "drivers/transport/memory_transport.hpp"
#include "drivers/transport/pty_transport.hpp"

using namespace gaitd;
using namespace gaitd::drivers;

namespace {
// Sends one counter byte every millisecond; echoes host bytes + 1; vanishes between two times.
class TickEmulator final : public Emulator {
 public:
  TickEmulator(std::int64_t gone_from, std::int64_t gone_until) : gone_from_(gone_from), gone_until_(gone_until) {}
  void on_host_bytes(std::span<const std::uint8_t> b, std::int64_t) override {
    for (auto x : b) echo_.push_back(static_cast<std::uint8_t>(x + 1));
  }
  void advance(std::int64_t now, std::vector<std::uint8_t>& out) override {
    if (start_ < 0) start_ = now;
    out.insert(out.end(), echo_.begin(), echo_.end());
    echo_.clear();
    while (next_ <= now) {
      out.push_back(static_cast<std::uint8_t>(count_++));
      next_ = (next_ < 0 ? now : next_) + 1'000'000;
    }
  }
  std::int64_t next_event_ns() const override { return echo_.empty() ? next_ : 0; }
  bool connected(std::int64_t now) const override {
    if (start_ < 0 || gone_from_ < 0) return true;
    const std::int64_t t = now - start_;
    return t < gone_from_ || t >= gone_until_;
  }

 private:
  std::int64_t gone_from_, gone_until_;
  std::int64_t start_ = -1;
  std::int64_t next_ = -1;
  int count_ = 0;
  std::vector<std::uint8_t> echo_;
};

std::size_t drain(Transport& t, std::int64_t total_ns, std::vector<std::uint8_t>* into = nullptr) {
  std::array<std::uint8_t, 256> buf{};
  std::size_t n = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::nanoseconds(total_ns);
  while (std::chrono::steady_clock::now() < deadline) {
    auto r = t.read(buf, 10'000'000);
    if (!r) break;
    n += *r;
    if (into) into->insert(into->end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(*r));
  }
  return n;
}
}  // namespace

TEST(EmulatorHost, StreamsOverAPtyAndAnswersCommands) {
  auto host = EmulatorHost::start_pty(std::make_unique<TickEmulator>(-1, -1), core::SteadyClock::instance(), {});
  ASSERT_TRUE(host) << host.error().message;
  auto port = PtyTransport::open((*host)->slave_path(), 115200);
  ASSERT_TRUE(port) << port.error().message;
  EXPECT_GT(drain(**port, 100'000'000), 20u);  // ~1 byte per ms
  const std::array<std::uint8_t, 1> cmd{0x41};
  ASSERT_TRUE((*port)->write(cmd));
  std::vector<std::uint8_t> got;
  drain(**port, 100'000'000, &got);
  EXPECT_NE(std::find(got.begin(), got.end(), 0x42), got.end());
}

TEST(EmulatorHost, DisconnectClosesThePortAndTheLinkPathFollowsTheNewPty) {
  const auto link = std::filesystem::temp_directory_path() / ("gaitd-test-link-" + std::to_string(::getpid()));
  auto host = EmulatorHost::start_pty(std::make_unique<TickEmulator>(100'000'000, 400'000'000),
                                      core::SteadyClock::instance(), {link.string()});
  ASSERT_TRUE(host) << host.error().message;
  auto port = PtyTransport::open(link.string(), 115200);
  ASSERT_TRUE(port);
  std::array<std::uint8_t, 64> buf{};
  Errc last = Errc::kOk;
  for (int i = 0; i < 100; ++i) {
    auto r = (*port)->read(buf, 20'000'000);
    if (!r) {
      last = r.error().code;
      break;
    }
  }
  EXPECT_EQ(last, Errc::kClosed);
  // Wait for the reconnect, then the stable path opens the new pty.
  for (int i = 0; i < 200 && (*host)->connections() < 2; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ((*host)->connections(), 2u);
  auto again = PtyTransport::open(link.string(), 115200);
  ASSERT_TRUE(again) << again.error().message;
  EXPECT_GT(drain(**again, 50'000'000), 5u);
  host->reset();
  std::filesystem::remove(link);
}

TEST(EmulatorHost, RunsOnAMemoryEnd) {
  auto [device_end, host_end] = MemoryTransport::pair();
  auto host = EmulatorHost::start_on(std::make_unique<TickEmulator>(-1, -1), std::move(device_end),
                                     core::SteadyClock::instance());
  EXPECT_GT(drain(*host_end, 50'000'000), 10u);
  host->stop();
}
