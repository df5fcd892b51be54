// The decode hot path makes no heap allocation per sample in steady state (DESIGN.md §2): this
// executable counts every operator new while a warmed-up session decodes MTData2 and MTData.
#include <gtest/gtest.h>

#include "drivers/xsens_mti/session.hpp"
#include "tests/support/counting_new.hpp"
#include "xsens_test_util.hpp"

namespace gaitd::drivers::xsens {
namespace {

using namespace test;  // NOLINT(google-build-using-namespace)

class NullSink final : public SessionSink {
 public:
  void on_stream(std::size_t, const core::StreamInfo&) override {}
  void on_sample(const core::RawSample& s) override { sum += s.acc.z(); }
  double sum = 0.0;
};

std::uint64_t allocations_while(XsensSession& session, const Bytes& bytes) {
  const std::uint64_t before = gaitd::test::allocation_count();
  for (std::size_t i = 0; i < bytes.size(); i += 977)  // odd read sizes: frames straddle reads
    session.on_bytes_in(std::span(bytes).subspan(i, std::min<std::size_t>(977, bytes.size() - i)), 0);
  return gaitd::test::allocation_count() - before;
}

TEST(XsensHotPath, Mtdata2DecodeDoesNotAllocate) {
  Bytes warm = output_configuration_ack(400), steady;
  for (int i = 0; i < 2000; ++i) {
    Mtdata2Sample s;
    s.counter = static_cast<std::uint16_t>(i);
    s.fine = 25u * i;
    s.acc = {0.001 * i, 0.0, 9.81};
    s.with_mag = i % 4 == 0;
    append(i < 10 ? warm : steady, mtdata2_frame(s));
  }
  NullSink sink;
  XsensSession session(sink, {});
  session.on_bytes_in(warm, 0);
  EXPECT_EQ(allocations_while(session, steady), 0u);
  EXPECT_EQ(session.stats().samples, 2000u);
}

TEST(XsensHotPath, LegacyDecodeWithGarbageDoesNotAllocate) {
  Bytes warm = configuration_frame(0x00300543, 960, 0x0002, 1, 38), steady;
  for (int i = 0; i < 2000; ++i) {
    append(i < 10 ? warm : steady,
           legacy_frame(static_cast<std::uint16_t>(i), {0, 0, 9.81}, core::Vec3::Zero(), core::Vec3::Zero()));
    if (i % 100 == 50) append(steady, Bytes{0xFA, 0x00, 0x13, 0xFA, 0xFF, 0x32});  // resyncs too
  }
  NullSink sink;
  XsensSession session(sink, {});
  session.on_bytes_in(warm, 0);
  EXPECT_EQ(allocations_while(session, steady), 0u);
  EXPECT_GT(session.stats().rejected_bytes, 0u);
  EXPECT_EQ(session.stats().samples, 2000u);
}

}  // namespace
}  // namespace gaitd::drivers::xsens
