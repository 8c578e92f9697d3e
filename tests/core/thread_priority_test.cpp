// Per-thread scheduling (core/thread_priority.h): nice and the real-time class are per thread
// and inherited by the threads started afterwards.
#include "core/thread_priority.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <thread>

namespace serdp {
namespace {

TEST(ThreadPriority, RaisingNiceIsPerThreadAndInherited) {
  const int main_nice = ThreadNice();
  int set = -100, inherited = -100;
  std::thread t([&] {
    const int want = std::min(19, ThreadNice() + 3);
    ASSERT_TRUE(SetThreadNice(want));  // raising a nice value needs no right
    set = ThreadNice();
    std::thread([&] { inherited = ThreadNice(); }).join();
  });
  t.join();
  EXPECT_EQ(set, std::min(19, main_nice + 3));
  EXPECT_EQ(inherited, set);
  EXPECT_EQ(ThreadNice(), main_nice) << "another thread's nice moved this one's";
}

// The suite runs where lowering a priority is allowed (CI runs as root with CAP_SYS_NICE, as
// lsd_slam_cli --rt-priority needs); elsewhere this fails and says why.
TEST(ThreadPriority, RealtimeClassRoundTrip) {
  EXPECT_FALSE(SetThreadRealtime(0));
  EXPECT_FALSE(SetThreadRealtime(100));
  int rt = -1, inherited = -1, back = -1, child_normal = -1;
  bool ok = false;
  std::thread t([&] {
    ok = SetThreadRealtime(3);
    rt = ThreadRealtimePriority();
    std::thread([&] {
      inherited = ThreadRealtimePriority();
      child_normal = SetThreadNormal() ? ThreadRealtimePriority() : -2;
    }).join();
    EXPECT_EQ(ThreadRealtimePriority(), rt) << "a child leaving the class moved its parent";
    EXPECT_TRUE(SetThreadNormal());
    back = ThreadRealtimePriority();
  });
  t.join();
  ASSERT_TRUE(ok) << "SCHED_RR not allowed here (needs CAP_SYS_NICE or RLIMIT_RTPRIO >= 3)";
  EXPECT_EQ(rt, 3);
  EXPECT_EQ(inherited, 3);
  EXPECT_EQ(child_normal, 0);
  EXPECT_EQ(back, 0);
  EXPECT_EQ(ThreadRealtimePriority(), 0) << "the test's own thread changed class";
}

}  // namespace
}  // namespace serdp
