#include <gtest/gtest.h>

#include <array>
#include <thread>

#include "drivers/transport/memory_transport.hpp"
#include "drivers/transport/pty_transport.hpp"

using namespace gaitd;
using namespace gaitd::drivers;

namespace {
std::vector<std::uint8_t> bytes(std::initializer_list<int> list) {
  std::vector<std::uint8_t> v;
  for (int b : list) v.push_back(static_cast<std::uint8_t>(b));
  return v;
}
}  // namespace

TEST(MemoryTransport, BytesFlowBothWaysAndTimeoutsReturnZero) {
  auto [a, b] = MemoryTransport::pair(16);
  std::array<std::uint8_t, 8> buf{};
  auto r = b->read(buf, 1'000'000);
  ASSERT_TRUE(r);
  EXPECT_EQ(*r, 0u);
  ASSERT_TRUE(a->write(bytes({0xFA, 0xFF, 0x30, 0x00, 0xD1})));
  r = b->read(buf, 1'000'000);
  ASSERT_TRUE(r);
  ASSERT_EQ(*r, 5u);
  EXPECT_EQ(buf[0], 0xFA);
  EXPECT_EQ(buf[4], 0xD1);
  ASSERT_TRUE(b->write(bytes({1, 2})));
  r = a->read(buf, 0);
  ASSERT_TRUE(r);
  EXPECT_EQ(*r, 2u);
}

TEST(MemoryTransport, BoundedAndCloseIsSeenAfterDraining) {
  auto [a, b] = MemoryTransport::pair(4);
  ASSERT_TRUE(a->write(bytes({1, 2, 3})));
  auto full = a->write(bytes({4, 5}));
  ASSERT_FALSE(full);
  EXPECT_EQ(full.error().code, Errc::kBusy);
  a->close();
  std::array<std::uint8_t, 8> buf{};
  auto r = b->read(buf, 0);
  ASSERT_TRUE(r);
  EXPECT_EQ(*r, 3u);
  r = b->read(buf, 0);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kClosed);
}

TEST(MemoryTransport, ReaderWakesWhenDataArrives) {
  auto [a, b] = MemoryTransport::pair();
  std::thread writer([&a] { ASSERT_TRUE(a->write(bytes({7}))); });
  std::array<std::uint8_t, 1> buf{};
  auto r = b->read(buf, 5'000'000'000);
  writer.join();
  ASSERT_TRUE(r);
  EXPECT_EQ(*r, 1u);
  EXPECT_EQ(buf[0], 7);
}

TEST(PtyTransport, RawBytesPassUnchangedThroughARealPty) {
  auto pair = open_pty_pair();
  ASSERT_TRUE(pair) << pair.error().message;
  auto slave = PtyTransport::open(pair->slave_path, 115200);
  ASSERT_TRUE(slave) << slave.error().message;
  // Bytes a line discipline would mangle (CR, LF, XON/XOFF, ^C, 0xFF) must arrive as sent.
  const auto payload = bytes({0x0D, 0x0A, 0x11, 0x13, 0x03, 0xFF, 0x00, 0x7F});
  ASSERT_TRUE(pair->master->write(payload));
  std::vector<std::uint8_t> got;
  std::array<std::uint8_t, 64> buf{};
  for (int i = 0; i < 50 && got.size() < payload.size(); ++i) {
    auto r = (*slave)->read(buf, 100'000'000);
    ASSERT_TRUE(r) << r.error().message;
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(*r));
  }
  EXPECT_EQ(got, payload);
  ASSERT_TRUE((*slave)->write(payload));
  got.clear();
  for (int i = 0; i < 50 && got.size() < payload.size(); ++i) {
    auto r = pair->master->read(buf, 100'000'000);
    ASSERT_TRUE(r) << r.error().message;
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(*r));
  }
  EXPECT_EQ(got, payload);
}

TEST(PtyTransport, VanishedDeviceReadsClosed) {
  auto pair = open_pty_pair();
  ASSERT_TRUE(pair);
  auto slave = PtyTransport::open(pair->slave_path, 115200);
  ASSERT_TRUE(slave);
  pair->master.reset();
  pair->slave_keepalive.reset();
  std::array<std::uint8_t, 8> buf{};
  auto r = (*slave)->read(buf, 1'000'000'000);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kClosed);
}

TEST(PtyTransport, MissingPathIsNotFoundAndNamesThePath) {
  auto r = PtyTransport::open("/dev/does-not-exist-gaitd", 115200);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kNotFound);
  EXPECT_NE(r.error().message.find("/dev/does-not-exist-gaitd"), std::string::npos);
}

TEST(PtyTransport, UnsupportedBaudIsAnError) {
  auto pair = open_pty_pair();
  ASSERT_TRUE(pair);
  auto slave = PtyTransport::open(pair->slave_path, 115200);
  ASSERT_TRUE(slave);
  EXPECT_FALSE((*slave)->set_baud(12345));
  EXPECT_TRUE((*slave)->set_baud(921600));
}
