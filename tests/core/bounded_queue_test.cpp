#include "core/bounded_queue.h"

#include <gtest/gtest.h>

#include <atomic>
#include <optional>
#include <stdexcept>
#include <thread>
#include <vector>

#include "core/read_ahead.h"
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

// ReadAhead (core/read_ahead.h): items in order, the end seen once, a reader error rethrown
// after the items read before it, and Stop() ends a reader blocked on a full queue.
TEST(ReadAhead, KeepsOrderAndRethrows) {
  int n = 0;
  ReadAhead<int> r(
      [&]() -> std::optional<int> {
        if (n == 5) throw std::runtime_error("bad frame");
        return n++;
      },
      2);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(r.Next(), i);
  EXPECT_THROW(r.Next(), std::runtime_error);
}

TEST(ReadAhead, EndsAndStops) {
  int n = 0;
  ReadAhead<int> done([&]() -> std::optional<int> { return n < 3 ? std::optional<int>(n++) : std::nullopt; }, 8);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(done.Next(), i);
  EXPECT_FALSE(done.Next());
  std::atomic<int> reads{0};
  ReadAhead<int> endless([&]() -> std::optional<int> { return reads++; }, 2);
  EXPECT_EQ(endless.Next(), 0);
  endless.Stop();  // joins a reader blocked on the full queue
  EXPECT_LE(reads.load(), 5);
}

// With a limit the source is read exactly that many times, however deep the queue: a consumer
// stopping at N (lsd_slam_cli --max-frames) leaves the source's counts at N items.
TEST(ReadAhead, StopsReadingAtTheLimit) {
  std::atomic<int> reads{0};
  {
    ReadAhead<int> r([&]() -> std::optional<int> { return reads++; }, 8, 3);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(r.Next(), i);
    EXPECT_FALSE(r.Next());  // the end after the limit, not a fourth item
    EXPECT_EQ(r.ready(), 0u);
  }
  EXPECT_EQ(reads.load(), 3);
  int n = 0;  // a source shorter than the limit ends as before
  ReadAhead<int> shorter([&]() -> std::optional<int> { return n < 2 ? std::optional<int>(n++) : std::nullopt; }, 8, 5);
  EXPECT_EQ(shorter.Next(), 0);
  EXPECT_EQ(shorter.Next(), 1);
  EXPECT_FALSE(shorter.Next());
}

}  // namespace serdp
