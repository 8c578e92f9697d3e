// SlamSystem worker threads (mapping, constraint search, optimisation) and shutdown.
#include <pthread.h>
#include <tbb/task_arena.h>

#include "core/thread_priority.h"
#include "slam_system_impl.h"

namespace serdp::lsdslam {

namespace {
// Named (per-thread CPU in /proc/PID/task/*/comm); in real time it yields to tracking
// (Options::realtime_worker_nice above the caller's nice, which it inherited). A worker is
// never in the real-time class, even when its caller is (lsd_slam_cli --rt-priority).
void SetUpWorker(const char* name, int nice) {
  pthread_setname_np(pthread_self(), name);
  if (ThreadRealtimePriority() > 0 && !SetThreadNormal()) spdlog::warn("lsdslam: a worker thread stays real-time");
  if (nice != ThreadNice() && !SetThreadNice(nice))
    spdlog::debug("lsdslam: could not lower a worker thread's priority");
}
}  // namespace

void SlamSystem::Impl::StartThreads() {
  if (!options.threaded) return;
  caller_nice = ThreadNice();
  const int nice = std::min(19, caller_nice + (realtime() ? options.realtime_worker_nice : 0));
  worker_nice = nice;  // SetUpWorker sets this absolute value
  mapping_thread = std::thread([this, nice] {
    SetUpWorker("lsd-mapping", nice);
    mapping_tid = ThreadId();  // after its nice: boosts come after
    Guard([this] {
      if (realtime() && options.realtime_mapping_threads > 0) {
        tbb::task_arena arena(options.realtime_mapping_threads);
        arena.execute([this] { MappingLoop(); });
      } else {
        MappingLoop();
      }
    });
  });
  // Offline, the mapping thread runs the constraint search itself (before the next keyframe).
  if (options.do_slam && realtime()) {
    constraint_thread = std::thread([this, nice] {
      SetUpWorker("lsd-constraints", nice);
      Guard([this] { ConstraintLoop(); });
    });
    optimization_thread = std::thread([this, nice] {
      SetUpWorker("lsd-optimize", nice);
      Guard([this] { OptimizationLoop(); });
    });
  }
}

// Called on the tracking thread. A real-time tracker (lsd_slam_cli --rt-priority) raises the
// mapping into the real-time class one below its own priority, else to its own nice.
void SlamSystem::Impl::BoostMapping(bool on) {
  if (on == mapping_boosted || mapping_tid == 0) return;
  const int rt = ThreadRealtimePriority();
  if (rt == 0 && worker_nice == caller_nice) return;
  std::lock_guard lock(timing_mutex);
  if (counts.mapping_boost_denied) return;
  const int tid = mapping_tid.load();
  const bool ok = rt > 0 ? (on ? SetThreadRealtime(tid, std::max(1, rt - 1)) : SetThreadNormal(tid))
                         : SetThreadNice(tid, on ? caller_nice : worker_nice);
  if (!ok) {
    counts.mapping_boost_denied = true;  // no right to lower a nice value: the static priorities stay
    spdlog::debug("lsdslam: cannot raise the mapping thread's priority (keyframe overdue)");
    return;
  }
  mapping_boosted = on;
  if (on) ++counts.mapping_boosts;
}

void SlamSystem::Impl::MappingLoop() {
  std::vector<MappingJob> batch;
  for (;;) {
    const auto tw = Clock::now();
    auto job = mapping_queue.Pop();
    const double ms = MsSince(tw);
    {
      std::lock_guard lock(timing_mutex);
      wait_mapping_ms += ms;
    }
    if (!job) break;
    int n = 1;
    if (realtime()) {  // everything tracked meanwhile: the newest frames are the ones to map
      batch.clear();
      batch.push_back(std::move(*job));
      while (auto more = mapping_queue.TryPop()) batch.push_back(std::move(*more));
      n = static_cast<int>(batch.size());
      ProcessRealtimeBatch(batch);
    } else {
      ProcessMappingJob(*job);
    }
    {
      std::lock_guard lock(mapped_mutex);
      jobs_done += n;
    }
    mapped_cv.notify_all();
  }
  mapped_cv.notify_all();
}

void SlamSystem::Impl::ConstraintLoop() {
  while (auto id = constraint_queue.Pop()) {
    FindConstraints(*id);
    optimization_queue.TryPush(1);  // coalesced: one pending token is enough
  }
}

void SlamSystem::Impl::OptimizationLoop() {
  while (optimization_queue.Pop()) RunOptimization(options.opt_iterations_per_run, 20);
}

void SlamSystem::Impl::Finish() {
  if (finished) return;
  finished = true;
  if (!initialized) return;
  if (options.threaded) {
    mapping_queue.Stop();
    if (mapping_thread.joinable()) mapping_thread.join();
  }
  RethrowWorkerError();
  // Mapping has stopped: drain the constraint search, then finalise the last keyframe here.
  const bool threaded = options.threaded;
  if (threaded) {
    constraint_queue.Stop();
    if (constraint_thread.joinable()) constraint_thread.join();
    optimization_queue.Stop();
    if (optimization_thread.joinable()) optimization_thread.join();
  }
  options.threaded = false;  // every thread is joined: FinalizeCurrent searches inline
  FinalizeCurrent();
  if (options.do_slam) RunOptimization(options.final_opt_iterations, 1);
  options.threaded = threaded;
  RethrowWorkerError();
}

}  // namespace serdp::lsdslam
