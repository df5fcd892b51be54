// ReplayTransport pacing against a ManualClock (speed 1, 2 and as fast as possible), chunk
// boundaries, end of recording, source errors, discarded writes, and raw files with and without a
// byte rate.
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <optional>
#include <string>
#include <unistd.h>
#include <vector>

#include "core/clock.hpp"
#include "drivers/transport/replay_transport.hpp"

namespace gaitd::drivers {
namespace {

constexpr std::int64_t kMs = 1'000'000;
using Bytes = std::vector<std::uint8_t>;

// What the capture reader will be: recorded (host_ns, bytes) chunks, optionally ending in an error.
class VectorSource final : public ReplaySource {
 public:
  struct Chunk {
    std::int64_t host_ns;
    Bytes bytes;
  };
  explicit VectorSource(std::vector<Chunk> chunks, std::optional<Error> error = std::nullopt)
      : chunks_(std::move(chunks)), error_(std::move(error)) {}
  Expected<bool> next(ReplayChunk& chunk) override {
    if (index_ == chunks_.size()) {
      if (error_) return *error_;
      return false;
    }
    chunk.host_ns = chunks_[index_].host_ns;
    chunk.bytes = chunks_[index_].bytes;
    ++index_;
    return true;
  }
  std::string describe() const override { return "test-capture"; }

 private:
  std::vector<Chunk> chunks_;
  std::optional<Error> error_;
  std::size_t index_ = 0;
};

std::unique_ptr<ReplayTransport> make(std::vector<VectorSource::Chunk> chunks, const core::Clock& clock, double speed,
                                      std::optional<Error> error = std::nullopt) {
  auto t = ReplayTransport::create(std::make_unique<VectorSource>(std::move(chunks), std::move(error)), clock,
                                   {.speed = speed, .name = {}});
  EXPECT_TRUE(t) << t.error().message;
  return std::move(*t);
}

// Reads once without waiting; returns the bytes (empty if nothing was due).
Bytes read_now(ReplayTransport& t, std::size_t max = 64) {
  Bytes buffer(max);
  auto n = t.read(buffer, 0);
  EXPECT_TRUE(n) << n.error().message;
  buffer.resize(n ? *n : 0);
  return buffer;
}

const std::vector<VectorSource::Chunk> kRecording = {
    {1'000 * kMs, {0xFA, 0xFF, 0x31, 0x00, 0xD0}},
    {1'010 * kMs, {0x01, 0x02, 0x03}},
    {1'030 * kMs, {0x04}},
    {1'030 * kMs, {0x05, 0x06}},
};

TEST(ReplayTransport, SpeedOneFollowsTheRecordedTimes) {
  core::ManualClock clock(500 * kMs);
  auto t = make(kRecording, clock, 1.0);
  EXPECT_EQ(t->describe(), "replay:test-capture");
  EXPECT_EQ(read_now(*t), kRecording[0].bytes) << "the first chunk is due when the replay starts";
  EXPECT_EQ(t->last_host_ns(), 1'000 * kMs);
  EXPECT_TRUE(read_now(*t).empty());
  EXPECT_EQ(t->next_due_ns(), 510 * kMs);
  clock.advance(10 * kMs - 1);
  EXPECT_TRUE(read_now(*t).empty()) << "1 ns before the second chunk is due";
  clock.advance(1);
  EXPECT_EQ(read_now(*t), kRecording[1].bytes);
  EXPECT_EQ(t->last_host_ns(), 1'010 * kMs);
  clock.advance(19 * kMs);
  EXPECT_TRUE(read_now(*t).empty());
  clock.advance(1 * kMs);
  EXPECT_EQ(read_now(*t), kRecording[2].bytes) << "chunks due together are still returned one per read";
  EXPECT_EQ(read_now(*t), kRecording[3].bytes);
  std::array<std::uint8_t, 8> buffer{};
  auto end = t->read(buffer, 0);
  ASSERT_FALSE(end);
  EXPECT_EQ(end.error().code, Errc::kClosed);
  EXPECT_NE(end.error().message.find("end of recording after 11 bytes"), std::string::npos) << end.error().message;
  auto again = t->read(buffer, 0);
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().code, Errc::kClosed) << "the end stays the end";
  EXPECT_EQ(t->bytes_read(), 11u);
  EXPECT_EQ(t->chunks_read(), 4u);
}

TEST(ReplayTransport, SpeedTwoHalvesTheGaps) {
  core::ManualClock clock(0);
  auto t = make(kRecording, clock, 2.0);
  EXPECT_EQ(read_now(*t), kRecording[0].bytes);
  clock.set(5 * kMs - 1);
  EXPECT_TRUE(read_now(*t).empty());
  clock.set(5 * kMs);
  EXPECT_EQ(read_now(*t), kRecording[1].bytes);
  clock.set(15 * kMs - 1);
  EXPECT_TRUE(read_now(*t).empty());
  clock.set(15 * kMs);
  EXPECT_EQ(read_now(*t), kRecording[2].bytes);
  EXPECT_EQ(read_now(*t), kRecording[3].bytes);
}

TEST(ReplayTransport, SpeedZeroIsAsFastAsPossibleAndKeepsChunkBoundaries) {
  core::ManualClock clock(0);
  auto t = make(kRecording, clock, 0.0);
  for (const auto& chunk : kRecording) EXPECT_EQ(read_now(*t), chunk.bytes) << "the clock never moved";
  std::array<std::uint8_t, 8> buffer{};
  auto end = t->read(buffer, 0);
  ASSERT_FALSE(end);
  EXPECT_EQ(end.error().code, Errc::kClosed);
}

TEST(ReplayTransport, SplitsAChunkAcrossSmallReads) {
  core::ManualClock clock(0);
  const Bytes ten = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9};
  auto t = make({{0, ten}, {0, {42}}}, clock, 1.0);
  EXPECT_EQ(read_now(*t, 4), Bytes({0, 1, 2, 3}));
  EXPECT_EQ(read_now(*t, 4), Bytes({4, 5, 6, 7}));
  EXPECT_EQ(read_now(*t, 4), Bytes({8, 9})) << "not merged with the next chunk";
  EXPECT_EQ(read_now(*t, 4), Bytes({42}));
}

TEST(ReplayTransport, ATimedOutReadReturnsNothingWhenTheClockDoesNotReachTheChunk) {
  core::ManualClock clock(0);
  auto t = make(kRecording, clock, 1.0);
  EXPECT_EQ(read_now(*t), kRecording[0].bytes);
  std::array<std::uint8_t, 8> buffer{};
  auto n = t->read(buffer, 1 * kMs);  // sleeps 1 ms of real time; the manual clock stays put
  ASSERT_TRUE(n) << n.error().message;
  EXPECT_EQ(*n, 0u);
  EXPECT_EQ(t->next_due_ns(), 10 * kMs);
}

TEST(ReplayTransport, WaitsOnARealClockUntilTheChunkIsDue) {
  const std::vector<VectorSource::Chunk> recording = {{0, {1}}, {2 * kMs, {2}}, {4 * kMs, {3}}};
  auto t = make(recording, core::SteadyClock::instance(), 1.0);
  std::array<std::uint8_t, 8> buffer{};
  for (std::uint8_t expected = 1; expected <= 3; ++expected) {
    auto n = t->read(buffer, 5'000 * kMs);  // far longer than any gap: the read must return data
    ASSERT_TRUE(n) << n.error().message;
    ASSERT_EQ(*n, 1u);
    EXPECT_EQ(buffer[0], expected);
  }
}

TEST(ReplayTransport, EmptyRecordsAndTimesBeforeTheFirstAreHarmless) {
  core::ManualClock clock(0);
  auto t = make({{100 * kMs, {}}, {100 * kMs, {1}}, {50 * kMs, {2}}, {200 * kMs, {}}, {300 * kMs, {3}}}, clock, 1.0);
  EXPECT_EQ(read_now(*t), Bytes({1}));
  EXPECT_EQ(read_now(*t), Bytes({2})) << "a time before the first chunk is due at once";
  EXPECT_TRUE(read_now(*t).empty());
  clock.set(200 * kMs);
  EXPECT_EQ(read_now(*t), Bytes({3}));
  EXPECT_EQ(t->chunks_read(), 3u) << "empty records are skipped";
}

TEST(ReplayTransport, ASourceErrorEndsTheReplayWithThatError) {
  core::ManualClock clock(0);
  auto t = make({{0, {7, 8}}}, clock, 0.0, make_error(Errc::kCorrupt, "cap.gcap: bad CRC at byte offset 4096"));
  EXPECT_EQ(read_now(*t), Bytes({7, 8}));
  std::array<std::uint8_t, 8> buffer{};
  for (int i = 0; i < 2; ++i) {
    auto n = t->read(buffer, 0);
    ASSERT_FALSE(n);
    EXPECT_EQ(n.error().code, Errc::kCorrupt);
    EXPECT_EQ(n.error().message, "cap.gcap: bad CRC at byte offset 4096");
  }
}

TEST(ReplayTransport, WritesAreDiscardedAndCountedAndFlushKeepsTheRecording) {
  core::ManualClock clock(0);
  auto t = make(kRecording, clock, 0.0);
  const Bytes go_to_config = {0xFA, 0xFF, 0x30, 0x00, 0xD1};
  ASSERT_TRUE(t->write(go_to_config));
  ASSERT_TRUE(t->write(go_to_config));
  EXPECT_EQ(t->writes(), 2u);
  EXPECT_EQ(t->bytes_discarded(), 10u);
  ASSERT_TRUE(t->set_baud(921600));
  EXPECT_EQ(t->baud(), 921600u);
  t->flush_input();
  EXPECT_EQ(t->flushes(), 1u);
  EXPECT_EQ(read_now(*t), kRecording[0].bytes) << "a flush drops nothing the live driver read";
}

TEST(ReplayTransport, RejectsBadSpeedAndMissingSource) {
  core::ManualClock clock(0);
  for (double speed : {-1.0, std::nan(""), HUGE_VAL}) {
    auto t = ReplayTransport::create(std::make_unique<VectorSource>(kRecording), clock, {.speed = speed, .name = {}});
    ASSERT_FALSE(t);
    EXPECT_EQ(t.error().code, Errc::kInvalidArgument);
  }
  auto none = ReplayTransport::create(nullptr, clock, {});
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().code, Errc::kInvalidArgument);
}

class RawFile : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = (std::filesystem::temp_directory_path() / ("gaitd_replay_" + std::to_string(::getpid()) + ".raw")).string();
    for (int i = 0; i < 1000; ++i) content_.push_back(static_cast<std::uint8_t>(i * 7));
    std::ofstream(path_, std::ios::binary)
        .write(reinterpret_cast<const char*>(content_.data()), static_cast<std::streamsize>(content_.size()));
  }
  void TearDown() override { std::filesystem::remove(path_); }
  std::string path_;
  Bytes content_;
};

TEST_F(RawFile, WithoutTimingIsServedAsFastAsItIsRead) {
  core::ManualClock clock(0);
  auto t = ReplayTransport::open_raw_file(path_, clock);
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_EQ((*t)->describe(), "replay:" + path_);
  Bytes got;
  std::array<std::uint8_t, 300> buffer{};
  while (true) {
    auto n = (*t)->read(buffer, 0);
    if (!n) {
      EXPECT_EQ(n.error().code, Errc::kClosed);
      break;
    }
    ASSERT_GT(*n, 0u) << "nothing is ever not yet due without timing";
    got.insert(got.end(), buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(*n));
  }
  EXPECT_EQ(got, content_);
}

TEST_F(RawFile, AtAByteRateFollowsTheRate) {
  core::ManualClock clock(0);
  // 100 000 B/s: 100-byte chunks, one per millisecond.
  auto t = ReplayTransport::open_raw_file(path_, clock, 100'000.0, 1.0);
  ASSERT_TRUE(t) << t.error().message;
  Bytes got;
  for (int ms = 0; ms < 10; ++ms) {
    Bytes chunk = read_now(**t, 4096);
    EXPECT_EQ(chunk.size(), 100u) << "at " << ms << " ms";
    got.insert(got.end(), chunk.begin(), chunk.end());
    if (ms < 9) {
      EXPECT_TRUE(read_now(**t, 4096).empty()) << "the next 100 bytes are not due before " << ms + 1 << " ms";
    }
    clock.advance(1 * kMs);
  }
  EXPECT_EQ(got, content_);
  std::array<std::uint8_t, 8> buffer{};
  auto end = (*t)->read(buffer, 0);
  ASSERT_FALSE(end);
  EXPECT_EQ(end.error().code, Errc::kClosed);
}

TEST_F(RawFile, MissingFileAndBadRateAreErrors) {
  core::ManualClock clock(0);
  auto missing = ReplayTransport::open_raw_file(path_ + ".absent", clock);
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, Errc::kNotFound);
  EXPECT_NE(missing.error().message.find(path_ + ".absent"), std::string::npos);
  auto bad_rate = ReplayTransport::open_raw_file(path_, clock, -3.0);
  ASSERT_FALSE(bad_rate);
  EXPECT_EQ(bad_rate.error().code, Errc::kInvalidArgument);
}

TEST(RawFileSource, ADirectoryIsAReadError) {
  auto source = RawFileSource::open(std::filesystem::temp_directory_path().string());
  ASSERT_TRUE(source) << "fopen accepts a directory; the read must fail cleanly";
  ReplayChunk chunk;
  auto got = (*source)->next(chunk);
  ASSERT_FALSE(got);
  EXPECT_EQ(got.error().code, Errc::kIo);
  EXPECT_NE(got.error().message.find("byte offset 0"), std::string::npos) << got.error().message;
}

}  // namespace
}  // namespace gaitd::drivers
