#include "core/thread_priority.h"

#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>

namespace serdp {

int ThreadId() { return static_cast<int>(syscall(SYS_gettid)); }

int ThreadNice() {
  errno = 0;  // getpriority may return -1 as a value
  const int n = getpriority(PRIO_PROCESS, static_cast<id_t>(ThreadId()));
  return errno == 0 ? n : 0;
}

bool SetThreadNice(int tid, int nice) {
  return setpriority(PRIO_PROCESS, static_cast<id_t>(tid), std::clamp(nice, -20, 19)) == 0;
}

bool SetThreadNice(int nice) { return SetThreadNice(ThreadId(), nice); }

bool SetThreadRealtime(int tid, int priority) {
  if (priority < 1 || priority > 99) return false;
  sched_param p{};
  p.sched_priority = priority;
  return sched_setscheduler(static_cast<pid_t>(tid), SCHED_RR, &p) == 0;
}

bool SetThreadRealtime(int priority) { return SetThreadRealtime(ThreadId(), priority); }

bool SetThreadNormal(int tid) {
  sched_param p{};
  return sched_setscheduler(static_cast<pid_t>(tid), SCHED_OTHER, &p) == 0;
}

bool SetThreadNormal() { return SetThreadNormal(ThreadId()); }

int ThreadRealtimePriority() {
  const int policy = sched_getscheduler(static_cast<pid_t>(ThreadId()));
  if (policy != SCHED_RR && policy != SCHED_FIFO) return 0;
  sched_param p{};
  return sched_getparam(static_cast<pid_t>(ThreadId()), &p) == 0 ? p.sched_priority : 0;
}

}  // namespace serdp
