#include "core/bounded_queue.h"

#include <gtest/gtest.h>

#include <thread>
#include <vector>

namespace serdp {

TEST(BoundedQueue, TryPushRefusesWhenFull) {
  BoundedQueue<int> q(2);
  EXPECT_TRUE(q.TryPush(1));
  EXPECT_TRUE(q.TryPush(2));
  EXPECT_FALSE(q.TryPush(3));
  EXPECT_EQ(q.Pop().value(), 1);
  EXPECT_TRUE(q.TryPush(3));
  EXPECT_EQ(q.high_water(), 2u);
}

TEST(BoundedQueue, StopDrainsThenEnds) {
  BoundedQueue<int> q(4);
  q.Push(1);
  q.Push(2);
  q.Stop();
  EXPECT_FALSE(q.Push(3));
  EXPECT_EQ(q.Pop().value(), 1);
  EXPECT_EQ(q.Pop().value(), 2);
  EXPECT_FALSE(q.Pop().has_value());
}

TEST(BoundedQueue, ProducerConsumerKeepsOrderAndBlocks) {
  BoundedQueue<int> q(3);
  constexpr int kN = 10000;
  std::thread producer([&] {
    for (int i = 0; i < kN; ++i) ASSERT_TRUE(q.Push(i));
    q.Stop();
  });
  std::vector<int> got;
  while (auto v = q.Pop()) got.push_back(*v);
  producer.join();
  ASSERT_EQ(got.size(), static_cast<size_t>(kN));
  for (int i = 0; i < kN; ++i) ASSERT_EQ(got[i], i);
  EXPECT_LE(q.high_water(), 3u);
}

TEST(BoundedQueue, StopWakesBlockedProducer) {
  BoundedQueue<int> q(1);
  q.Push(0);
  std::thread producer([&] { EXPECT_FALSE(q.Push(1)); });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  q.Stop();
  producer.join();
}

}  // namespace serdp
