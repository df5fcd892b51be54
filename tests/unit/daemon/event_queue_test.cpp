// The server's hand-off (daemon/gaitd/event_queue.hpp): bounded, by value, several producers and
// one consumer, as device, pipeline, recorder and server threads publish into it at once.
#include "daemon/gaitd/event_queue.hpp"

#include <atomic>
#include <gtest/gtest.h>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "daemon/gaitd/backend.hpp"

namespace gaitd::daemon {
namespace {

struct Item {
  int producer = -1;
  int seq = -1;
  std::string payload;  // not trivially copyable, like an Event's line
};

TEST(BoundedQueue, FullRefusesWithoutTouchingTheValueAndFreesACellPerPop) {
  BoundedQueue<Item> queue(3);  // rounded up to 4
  ASSERT_EQ(queue.capacity(), 4u);
  for (int i = 0; i < 4; ++i) {
    Item item{0, i, std::string(100, 'a' + i)};
    ASSERT_TRUE(queue.push(std::move(item)));
  }
  Item refused{0, 4, std::string(100, 'z')};
  EXPECT_FALSE(queue.push(std::move(refused)));
  EXPECT_EQ(refused.payload, std::string(100, 'z')) << "a refused push leaves the value with the caller";
  Item out;
  ASSERT_TRUE(queue.pop(out));
  EXPECT_EQ(out.seq, 0);
  EXPECT_TRUE(queue.push(std::move(refused)));
  for (int expected : {1, 2, 3, 4}) {
    ASSERT_TRUE(queue.pop(out));
    EXPECT_EQ(out.seq, expected);
  }
  EXPECT_FALSE(queue.pop(out));
}

TEST(BoundedQueue, PopReleasesWhatTheElementOwned) {
  // A SEGMENT's profile must not stay alive in a cell once the server thread has it.
  BoundedQueue<Event> queue(4);
  auto profile = std::make_shared<const SegmentProfileData>();
  Event event;
  event.profile = profile;
  event.line = std::string(200, 'x');
  ASSERT_TRUE(queue.push(std::move(event)));
  EXPECT_EQ(profile.use_count(), 2);
  Event out;
  ASSERT_TRUE(queue.pop(out));
  EXPECT_EQ(out.line.size(), 200u);
  out = Event{};
  EXPECT_EQ(profile.use_count(), 1) << "the queue kept a reference";
}

TEST(BoundedQueue, ManyProducersOneConsumerEveryItemOnceInEachProducersOrder) {
  // Producers that meet a full queue (small on purpose) keep their item and try again, so every item
  // must come out once, in its producer's order, whatever the interleaving.
  constexpr int kProducers = 4;
  constexpr int kItems = 20'000;
  BoundedQueue<Item> queue(64);
  std::atomic<int> running{kProducers};
  std::vector<std::thread> producers;
  for (int p = 0; p < kProducers; ++p)
    producers.emplace_back([&, p] {
      for (int i = 0; i < kItems; ++i) {
        Item item{p, i, std::to_string(i)};
        while (!queue.push(std::move(item))) {
          ASSERT_EQ(item.seq, i) << "a refused push left the item to its producer";
          std::this_thread::yield();
        }
      }
      running.fetch_sub(1);
    });
  std::vector<std::vector<int>> seen(kProducers);
  Item out;
  const auto take = [&] {
    while (queue.pop(out)) {
      ASSERT_EQ(out.payload, std::to_string(out.seq));
      seen[out.producer].push_back(out.seq);
    }
  };
  while (running.load() > 0) {
    take();
    std::this_thread::yield();
  }
  for (auto& t : producers) t.join();
  take();
  std::vector<int> expected(kItems);
  for (int i = 0; i < kItems; ++i) expected[i] = i;
  for (int p = 0; p < kProducers; ++p) EXPECT_EQ(seen[p], expected) << "producer " << p;
}

}  // namespace
}  // namespace gaitd::daemon
