#pragma once
// Per-thread scheduling (Linux: nice and policy are per thread; threads inherit them at start).
// Real time: the SLAM's workers run at a higher nice than the tracking thread
// (lsdslam::Options::realtime_worker_nice); lsd_slam_cli --rt-priority puts the tracking and
// reading threads in the real-time class, so other processes cannot starve them.
namespace serdp {

// The calling thread's nice value (-20 .. 19).
int ThreadNice();
// Sets the calling thread's nice value (clamped to -20 .. 19); false when it is not allowed
// (lowering it needs CAP_SYS_NICE or a large enough RLIMIT_NICE). Raising is always allowed.
bool SetThreadNice(int nice);
// The same for another thread of this process, by its kernel thread id (gettid).
bool SetThreadNice(int tid, int nice);
// The calling thread's kernel thread id.
int ThreadId();
// Puts the calling thread in the round-robin real-time class at `priority` (1 .. 99): it then
// runs before every normal thread of the machine whatever their nice (the kernel still keeps 5 %
// for them). Needs CAP_SYS_NICE or RLIMIT_RTPRIO >= priority; false when not allowed. Threads
// it starts afterwards inherit it.
bool SetThreadRealtime(int priority);
bool SetThreadRealtime(int tid, int priority);  // another thread of this process
// Back to the normal class (nice unchanged); always allowed.
bool SetThreadNormal();
bool SetThreadNormal(int tid);
// The calling thread's real-time priority, 0 for a normal thread.
int ThreadRealtimePriority();

}  // namespace serdp
