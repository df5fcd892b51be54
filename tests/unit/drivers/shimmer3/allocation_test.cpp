// The decode hot path (framing, layout decode, timestamp unwrap, sample emission) makes no heap
// allocation per packet in steady state (DESIGN.md §2), with and without CRC, through resyncs,
// in-stream responses and held timestamps.
#include <gtest/gtest.h>

#include "drivers/shimmer3/hints.hpp"
#include "drivers/shimmer3/session.hpp"
#include "test_support.hpp"
#include "tests/support/counting_new.hpp"

namespace gaitd::drivers::shimmer3 {
namespace {

using testing::make_inquiry;
using testing::make_packet;
using testing::PacketValues;

struct CountingSink final : SessionSink {
  std::uint64_t samples = 0;
  void on_stream(std::size_t, const core::StreamInfo&) override {}
  void on_sample(const core::RawSample&) override { ++samples; }
};

std::vector<std::uint8_t> traffic(std::uint32_t first_ts, int packets, int crc, bool damage) {
  std::vector<std::uint8_t> bytes;
  for (int k = 0; k < packets; ++k) {
    PacketValues v;
    v.ts = first_ts + 64u * static_cast<unsigned>(k);
    v.wr[0] = 16 * (k % 50);
    auto p = make_packet(v, 3, false, true, crc);
    if (damage && k % 17 == 5) p[1 + k % 3] ^= 0x40;  // a damaged timestamp
    if (damage && k % 23 == 7) p.resize(p.size() / 2);  // a cut packet: resync
    bytes.insert(bytes.end(), p.begin(), p.end());
    if (k % 31 == 11) {
      std::vector<std::uint8_t> status = {0xFF, 0x8A, 0x71, 0x10};
      if (crc > 0) {
        std::uint8_t c[2];
        write_crc(status, crc, c);
        status.insert(status.end(), c, c + crc);
      }
      bytes.insert(bytes.end(), status.begin(), status.end());
    }
  }
  return bytes;
}

void expect_no_allocation(Shimmer3Session& session, CountingSink& sink, int crc, bool damage) {
  // Warm up (streams announced, buffers touched), then measure.
  const auto warm = traffic(1000, 200, crc, damage);
  session.on_bytes_in(warm, 0);
  const auto bytes = traffic(1000 + 64 * 200, 5000, crc, damage);
  const std::uint64_t samples = sink.samples;
  const std::size_t before = gaitd::test::allocation_count();
  for (std::size_t pos = 0; pos < bytes.size(); pos += 997)
    session.on_bytes_in(std::span<const std::uint8_t>(bytes).subspan(pos, std::min<std::size_t>(997, bytes.size() - pos)),
                        0);
  const std::size_t allocations = gaitd::test::allocation_count() - before;
  // Nearly every packet decodes (5000 sent, two streams; a damaged or cut one is lost, and without
  // CRC also one whose next packet is both: nothing after it can vouch for it).
  EXPECT_GT(sink.samples - samples, 8900u);
  EXPECT_EQ(allocations, 0u) << "heap allocations while decoding " << (sink.samples - samples) << " samples";
}

TEST(Shimmer3Allocation, RawStreamWithoutCrc) {
  CountingSink sink;
  SessionOptions options;
  options.hints["inquiry"] = shimmer3::hex_text(make_inquiry(64, false, true, 2));
  Shimmer3Session session(sink, options);
  expect_no_allocation(session, sink, 0, true);
  EXPECT_GT(session.stats().resyncs, 0u);
}

TEST(Shimmer3Allocation, LogAndStreamWithCrc) {
  CountingSink sink;
  Shimmer3Session session(sink, SessionOptions{});
  std::vector<std::uint8_t> ack = {0xFF};
  std::uint8_t c[2];
  write_crc(ack, 2, c);
  ack.insert(ack.end(), c, c + 2);
  session.on_bytes_out(std::vector<std::uint8_t>{0x8B, 0x02});
  session.on_bytes_in(ack, 0);
  session.on_bytes_out(std::vector<std::uint8_t>{0x01});
  session.on_bytes_in(make_inquiry(64, false, true, 2, 2), 0);
  session.on_bytes_out(std::vector<std::uint8_t>{0x07});
  session.on_bytes_in(ack, 0);
  expect_no_allocation(session, sink, 2, false);
  EXPECT_EQ(session.stats().rejected_bytes, 0u);
}

}  // namespace
}  // namespace gaitd::drivers::shimmer3
