// Xbus framing: every worked frame of xbus.md §1, extended length, checksums, the SDK's resync
// rules, bounded buffering, message and error names.
#include <gtest/gtest.h>
#include <numeric>
#include <vector>

#include "drivers/xsens_mti/framer.hpp"
#include "drivers/xsens_mti/xbus.hpp"

namespace gaitd::drivers::xsens {
namespace {

using Bytes = std::vector<std::uint8_t>;

struct Collected {
  std::uint8_t bid;
  std::uint8_t mid;
  Bytes payload;
};

std::vector<Collected> feed(Framer& framer, const Bytes& bytes) {
  std::vector<Collected> out;
  framer.push(bytes, [&](const Frame& f) { out.push_back({f.bid, f.mid, Bytes(f.payload.begin(), f.payload.end())}); });
  return out;
}

TEST(XbusFrames, WorkedExamplesOfTheReference) {
  // xbus.md §1 "Handy frames" (all computed and verified there).
  struct Case {
    std::uint8_t mid;
    Bytes payload;
    Bytes expected;
  };
  const std::vector<Case> cases = {
      {mid::kGoToConfig, {}, {0xFA, 0xFF, 0x30, 0x00, 0xD1}},
      {mid::kGoToConfigAck, {}, {0xFA, 0xFF, 0x31, 0x00, 0xD0}},
      {mid::kGoToMeasurement, {}, {0xFA, 0xFF, 0x10, 0x00, 0xF1}},
      {mid::kGoToMeasurementAck, {}, {0xFA, 0xFF, 0x11, 0x00, 0xF0}},
      {mid::kReset, {}, {0xFA, 0xFF, 0x40, 0x00, 0xC1}},
      {mid::kWakeUp, {}, {0xFA, 0xFF, 0x3E, 0x00, 0xC3}},
      {mid::kWakeUpAck, {}, {0xFA, 0xFF, 0x3F, 0x00, 0xC2}},
      {mid::kReqDid, {}, {0xFA, 0xFF, 0x00, 0x00, 0x01}},
      {mid::kReqProductCode, {}, {0xFA, 0xFF, 0x1C, 0x00, 0xE5}},
      {mid::kReqFwRev, {}, {0xFA, 0xFF, 0x12, 0x00, 0xEF}},
      {mid::kReqHardwareVersion, {}, {0xFA, 0xFF, 0x1E, 0x00, 0xE3}},
      {mid::kReqConfiguration, {}, {0xFA, 0xFF, 0x0C, 0x00, 0xF5}},
      {mid::kOutputConfiguration, {}, {0xFA, 0xFF, 0xC0, 0x00, 0x41}},
      {mid::kBaudrate, {}, {0xFA, 0xFF, 0x18, 0x00, 0xE9}},
      {mid::kBaudrate, {0x02}, {0xFA, 0xFF, 0x18, 0x01, 0x02, 0xE6}},
      {mid::kOutputMode, {}, {0xFA, 0xFF, 0xD0, 0x00, 0x31}},
      {mid::kOutputSettings, {}, {0xFA, 0xFF, 0xD2, 0x00, 0x2F}},
      {mid::kPeriod, {}, {0xFA, 0xFF, 0x04, 0x00, 0xFD}},
      {mid::kPeriod, {0x04, 0x80}, {0xFA, 0xFF, 0x04, 0x02, 0x04, 0x80, 0x77}},
      {mid::kRestoreFactoryDef, {}, {0xFA, 0xFF, 0x0E, 0x00, 0xF3}},
      {mid::kReqData, {}, {0xFA, 0xFF, 0x34, 0x00, 0xCD}},
      {mid::kStringOutputType, {0x00, 0x00}, {0xFA, 0xFF, 0x8E, 0x02, 0x00, 0x00, 0x71}},
      {mid::kOptionFlags,
       {0x00, 0x00, 0x00, 0x10, 0x00, 0x00, 0x00, 0x00},
       {0xFA, 0xFF, 0x48, 0x08, 0x00, 0x00, 0x00, 0x10, 0x00, 0x00, 0x00, 0x00, 0xA1}},
  };
  for (const Case& c : cases) {
    EXPECT_EQ(make_frame(c.mid, c.payload), c.expected) << message_name(c.mid);
    Framer framer;
    const auto frames = feed(framer, c.expected);
    ASSERT_EQ(frames.size(), 1u);
    EXPECT_EQ(frames[0].bid, 0xFF);
    EXPECT_EQ(frames[0].mid, c.mid);
    EXPECT_EQ(frames[0].payload, c.payload);
  }
}

TEST(XbusFrames, ChecksumMakesTheSumAfterThePreambleZero) {
  const Bytes frame = make_frame(0x36, Bytes{1, 2, 3, 250, 251});
  unsigned sum = std::accumulate(frame.begin() + 1, frame.end(), 0u);
  EXPECT_EQ(sum & 0xFF, 0u);
  EXPECT_EQ(checksum_for(Bytes{0xFF, 0x30, 0x00}), 0xD1);
}

TEST(XbusFrames, ExtendedLengthFor300BytePayload) {
  Bytes payload(300);
  for (std::size_t i = 0; i < payload.size(); ++i) payload[i] = static_cast<std::uint8_t>(i * 7);
  const Bytes frame = make_frame(mid::kMtData2, payload);
  // xbus.md §1: `FA FF 36 FF 01 2C …`, 7 bytes of overhead.
  ASSERT_EQ(frame.size(), 307u);
  EXPECT_EQ((Bytes{frame.begin(), frame.begin() + 6}), (Bytes{0xFA, 0xFF, 0x36, 0xFF, 0x01, 0x2C}));
  Framer framer;
  const auto frames = feed(framer, frame);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].payload, payload);
}

TEST(XbusFrames, LengthFormSwitchesAt255) {
  EXPECT_EQ(make_frame(0x36, Bytes(254)).size(), 254u + 5);
  EXPECT_EQ(make_frame(0x36, Bytes(254))[3], 254);
  const Bytes f255 = make_frame(0x36, Bytes(255));
  EXPECT_EQ(f255.size(), 255u + 7);
  EXPECT_EQ(f255[3], 0xFF);
  EXPECT_EQ(f255[4], 0x00);
  EXPECT_EQ(f255[5], 0xFF);
}

TEST(XbusFramer, AcceptsTheLargestPayloadAndRejectsOneMore) {
  Framer framer;
  const Bytes largest = make_frame(0x91, Bytes(kMaxPayload, 0x11));
  auto frames = feed(framer, largest);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].payload.size(), kMaxPayload);

  // A hand-built header claiming 8186 bytes: skipped as a bad length, the following frame is found.
  Framer over;
  feed(over, Bytes{0xFA, 0xFF, 0x36, 0xFF, 0x1F, 0xFA});
  EXPECT_EQ(over.counters().bad_length, 1u);
  Bytes bad = {0xFA, 0xFF, 0x36, 0xFF, 0x20, 0x00};  // 8192
  const Bytes ack = make_frame(mid::kGoToConfigAck);
  bad.insert(bad.end(), ack.begin(), ack.end());
  Framer second;
  frames = feed(second, bad);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].mid, mid::kGoToConfigAck);
  EXPECT_EQ(second.counters().bad_length, 1u);
  EXPECT_EQ(second.counters().rejected_bytes, 6u);
  EXPECT_EQ(second.buffered(), 0u);
}

TEST(XbusFramer, GarbageBeforeAndBetweenFramesIsCountedAndSkipped) {
  const Bytes a = make_frame(mid::kGoToConfigAck);
  const Bytes b = make_frame(mid::kDeviceId, Bytes{0x03, 0x70, 0x01, 0x23});
  Bytes stream = {0x00, 0x13, 0x37};  // starts mid-frame
  stream.insert(stream.end(), a.begin(), a.end());
  stream.insert(stream.end(), {0x55, 0x66});
  stream.insert(stream.end(), b.begin(), b.end());
  Framer framer;
  const auto frames = feed(framer, stream);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[1].payload, (Bytes{0x03, 0x70, 0x01, 0x23}));
  EXPECT_EQ(framer.counters().rejected_bytes, 5u);
  EXPECT_EQ(framer.counters().resyncs, 2u);
  EXPECT_EQ(framer.counters().frames, 2u);
}

TEST(XbusFramer, FalsePreambleWithZeroBidAndMidIsSkipped) {
  // xbus.md §1 rule 2: `FA 00 00` is not a frame start even though `FA 00 00 00 00` would checksum.
  Bytes stream = {0xFA, 0x00, 0x00, 0x00, 0x00};
  const Bytes ack = make_frame(mid::kWakeUp);
  stream.insert(stream.end(), ack.begin(), ack.end());
  Framer framer;
  const auto frames = feed(framer, stream);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].mid, mid::kWakeUp);
  EXPECT_EQ(framer.counters().false_preambles, 1u);
  EXPECT_EQ(framer.counters().rejected_bytes, 5u);
}

TEST(XbusFramer, BadChecksumTriesTheNextPreamble) {
  // A corrupt length byte (0x40) makes the first frame swallow the next one; the checksum fails
  // and the framer finds the hidden frame behind it (xbus.md §1 rule 4).
  Bytes stream = make_frame(mid::kGoToConfigAck);
  stream[3] = 0x07;  // claims 7 payload bytes
  const Bytes hidden = make_frame(mid::kDeviceId, Bytes{0, 0x30, 0x05, 0x43});
  stream.insert(stream.end(), hidden.begin(), hidden.end());
  Framer framer;
  const auto frames = feed(framer, stream);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].mid, mid::kDeviceId);
  EXPECT_EQ(framer.counters().bad_checksum, 1u);
  EXPECT_EQ(framer.counters().rejected_bytes, 5u);
}

TEST(XbusFramer, IncompleteFramesWaitForMoreBytes) {
  const Bytes frame = make_frame(mid::kMtData2, Bytes(40, 0x42));
  Framer framer;
  for (std::size_t i = 0; i + 1 < frame.size(); ++i) {
    EXPECT_TRUE(feed(framer, Bytes{frame[i]}).empty()) << i;
    EXPECT_EQ(framer.buffered(), i + 1);
  }
  const auto frames = feed(framer, Bytes{frame.back()});
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].payload, Bytes(40, 0x42));
  EXPECT_EQ(framer.counters().rejected_bytes, 0u);
}

TEST(XbusFramer, EverySplitPointGivesTheSameFrames) {
  Bytes stream = {0x01, 0x02};
  for (int i = 0; i < 5; ++i) {
    const Bytes f =
        make_frame(mid::kMtData2, Bytes(static_cast<std::size_t>(10 + 120 * i), static_cast<std::uint8_t>(i)));
    stream.insert(stream.end(), f.begin(), f.end());
    stream.push_back(0xFA);  // a stray preamble between frames
  }
  Framer whole;
  const auto expected = feed(whole, stream);
  ASSERT_EQ(expected.size(), 5u);
  for (std::size_t cut = 0; cut <= stream.size(); ++cut) {
    Framer split;
    auto frames = feed(split, Bytes(stream.begin(), stream.begin() + cut));
    auto rest = feed(split, Bytes(stream.begin() + cut, stream.end()));
    frames.insert(frames.end(), rest.begin(), rest.end());
    ASSERT_EQ(frames.size(), expected.size()) << "cut " << cut;
    for (std::size_t i = 0; i < frames.size(); ++i) EXPECT_EQ(frames[i].payload, expected[i].payload);
    EXPECT_EQ(split.counters().rejected_bytes, whole.counters().rejected_bytes) << "cut " << cut;
  }
}

TEST(XbusFramer, BufferNeverExceedsOneFrame) {
  // A header promising the maximum payload, then a megabyte without a single preamble: the framer
  // waits for the frame, rejects it at its checksum and skips the rest without storing it.
  Bytes stream = {0xFA, 0xFF, 0x36, 0xFF, 0x1F, 0xF9};
  Framer framer;
  feed(framer, stream);
  EXPECT_EQ(framer.buffered(), 6u);
  const Bytes junk(1 << 20, 0x5A);
  feed(framer, junk);
  EXPECT_LE(framer.buffered(), kMaxFrame);
  EXPECT_EQ(framer.buffered(), 0u);
  EXPECT_EQ(framer.counters().bad_checksum, 1u);
  EXPECT_EQ(framer.counters().rejected_bytes, stream.size() + junk.size());
}

TEST(XbusNames, MessagesAndErrorCodesByName) {
  EXPECT_STREQ(message_name(0x31), "GoToConfigAck");
  EXPECT_STREQ(message_name(0x36), "MTData2");
  EXPECT_EQ(message_name(0x7B), nullptr);
  EXPECT_STREQ(error_name(0x03), "invalid period");
  EXPECT_STREQ(error_name(0x04), "invalid / unimplemented message");
  EXPECT_STREQ(error_name(0x29), "data overflow (baud rate too low)");
  EXPECT_EQ(error_name(0x99), nullptr);
  EXPECT_EQ(describe_error(Bytes{0x04}), "Error 0x04 (invalid / unimplemented message)");
  EXPECT_EQ(describe_error(Bytes{0x28, 1, 2, 3, 4, 5}), "Error 0x28 (device error) data 01 02 03 04 05");
  EXPECT_EQ(describe_error(Bytes{0x99}), "Error 0x99 (unlisted code)");
  EXPECT_EQ(describe_error(Bytes{}), "Error without a code");
  EXPECT_EQ(baud_from_code(0x02), 115200u);
  EXPECT_EQ(baud_from_code(0x80), 921600u);
  EXPECT_EQ(baud_from_code(0x0E), 0u);
}

}  // namespace
}  // namespace gaitd::drivers::xsens
