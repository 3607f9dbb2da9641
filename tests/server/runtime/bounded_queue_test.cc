#include "server/runtime/bounded_queue.h"

#include <gtest/gtest.h>

#include <string>
#include <thread>
#include <vector>

namespace ltnav::server::runtime {
namespace {

TEST(BoundedQueue, TryPushRefusesWhenFullAndCounts) {
  BoundedQueue<int> q(2);

  EXPECT_TRUE(q.TryPush(1));
  EXPECT_TRUE(q.TryPush(2));
  EXPECT_FALSE(q.TryPush(3));

  EXPECT_EQ(q.refused(), 1u);
  EXPECT_EQ(*q.TryPop(), 1);
  EXPECT_EQ(*q.TryPop(), 2);
  EXPECT_FALSE(q.TryPop().has_value());
}

TEST(BoundedQueue, PushDropOldestKeepsTheNewest) {
  BoundedQueue<std::string> q(3);

  for (const char* s : {"a", "b", "c", "d", "e"}) q.PushDropOldest(s);

  EXPECT_EQ(q.dropped(), 2u);
  EXPECT_EQ(*q.TryPop(), "c");
  EXPECT_EQ(*q.TryPop(), "d");
  EXPECT_EQ(*q.TryPop(), "e");
}

TEST(BoundedQueue, ConcurrentProducersLoseNothingBelowCapacity) {
  constexpr int kThreads = 4;
  constexpr int kEach = 500;
  BoundedQueue<int> q(kThreads * kEach);

  std::vector<std::thread> producers;
  for (int t = 0; t < kThreads; ++t) {
    producers.emplace_back([&q, t] {
      for (int i = 0; i < kEach; ++i) EXPECT_TRUE(q.TryPush(t * kEach + i));
    });
  }
  for (auto& p : producers) p.join();

  std::vector<bool> seen(kThreads * kEach, false);
  while (auto v = q.TryPop()) seen[*v] = true;
  EXPECT_EQ(std::count(seen.begin(), seen.end(), true), kThreads * kEach);
}

TEST(BoundedQueueDeathTest, ZeroCapacityIsABug) {
  EXPECT_DEATH(BoundedQueue<int>(0), "queue capacity 0");
}

}  // namespace
}  // namespace ltnav::server::runtime
