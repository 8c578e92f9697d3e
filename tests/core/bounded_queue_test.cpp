#include "core/bounded_queue.h"

#include <gtest/gtest.h>

#include <atomic>
#include <optional>
#include <thread>
#include <vector>

#include "test_util.h"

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
  std::atomic<pid_t> tid{0};
  std::atomic<bool> returned{false};
  std::thread producer([&] {
    tid = test::ThreadId();
    EXPECT_FALSE(q.Push(1));
    returned = true;
  });
  while (tid.load() == 0) std::this_thread::yield();
  // Stop() only once the producer provably sleeps in Push (a full queue), not before it got there.
  ASSERT_TRUE(test::WaitUntilBlocked(tid.load()));
  EXPECT_FALSE(returned.load());
  q.Stop();
  producer.join();
  EXPECT_TRUE(returned.load());
  EXPECT_EQ(q.size(), 1u);  // the refused item was not queued
}

TEST(BoundedQueue, StopWakesBlockedConsumer) {
  BoundedQueue<int> q(1);
  std::atomic<pid_t> tid{0};
  std::optional<int> got = 7;
  std::thread consumer([&] {
    tid = test::ThreadId();
    got = q.Pop();
  });
  while (tid.load() == 0) std::this_thread::yield();
  ASSERT_TRUE(test::WaitUntilBlocked(tid.load()));
  q.Stop();
  consumer.join();
  EXPECT_FALSE(got.has_value());
}

}  // namespace serdp
