// SlamSystem worker threads (mapping, constraint search, optimisation) and shutdown.
#include "slam_system_impl.h"

namespace serdp::lsdslam {

void SlamSystem::Impl::StartThreads() {
  if (!options.threaded) return;
  mapping_thread = std::thread([this] { Guard([this] { MappingLoop(); }); });
  // Offline, the mapping thread runs the constraint search itself (before the next keyframe).
  if (options.do_slam && realtime()) {
    constraint_thread = std::thread([this] { Guard([this] { ConstraintLoop(); }); });
    optimization_thread = std::thread([this] { Guard([this] { OptimizationLoop(); }); });
  }
}

void SlamSystem::Impl::MappingLoop() {
  for (;;) {
    const auto tw = Clock::now();
    auto job = mapping_queue.Pop();
    const double ms = MsSince(tw);
    {
      std::lock_guard lock(timing_mutex);
      wait_mapping_ms += ms;
    }
    if (!job) break;
    ProcessMappingJob(*job);
    {
      std::lock_guard lock(mapped_mutex);
      ++jobs_done;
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
