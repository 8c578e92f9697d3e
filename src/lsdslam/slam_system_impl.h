#pragma once
// SlamSystem internals shared by its translation units (not a public header): the state
// of the tracking, mapping, constraint-search and optimisation stages (slam_system.h).
#include <spdlog/spdlog.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "core/bounded_queue.h"
#include "core/error.h"
#include "lsdslam/slam_system.h"
#include "lsdslam/tracker.h"

namespace serdp::lsdslam {

namespace detail {

using Clock = std::chrono::steady_clock;
inline double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}
inline double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

struct Keyframe {
  int id = -1;
  FramePtr frame;
  int parent = -1;
  std::shared_ptr<const TrackingReference> ref;  // of the final depth (or latest while active)
  std::shared_ptr<const DepthLevels> depth;
  std::vector<DepthHypothesis> saved;  // for re-activation
  float depth_ratio = NAN;             // health: propagated / measured inverse depth (median)
  int depth_ratio_points = 0;
  float depth_check_share = NAN;     // health: share of the carried-over depth the measurement covers
  bool from_degraded_frame = false;  // its frame failed a health criterion (set before publishing)
  std::atomic<bool> finalized{false};
  // The keyframe's right-image pyramid while it is active (Options::tracking_right_baseline;
  // the mapping thread's, built on first use, dropped at finalisation).
  std::shared_ptr<const Frame> right;
};
using KeyframePtr = std::shared_ptr<Keyframe>;

struct FrameRecord {
  int frame_id;
  double t;
  int kf;
  SE3 kf_from_frame;
  bool lost;
  FrameHealth health;
};

struct MappingJob {
  MappingFrame mf;
  int kf_id = -1;              // keyframe the frame was tracked against
  bool make_keyframe = false;  // switch keyframe at this frame
  int reactivate_kf = -1;      // relocalisation: switch to this keyframe
  // Health (lsdslam/health.h) at tracking time: the frame failed a criterion itself (or is
  // relocalised, or its keyframe's depth check failed); `degraded` also when its keyframe was
  // made from such a frame. Edges it measures are weighted by health_degraded_edge_weight.
  bool first_pass_degraded = false, degraded = false;
};

struct Acc {
  double sum = 0;
  int n = 0;
  void Add(double ms) {
    sum += ms;
    ++n;
  }
  double Mean() const { return n ? sum / n : 0; }
};

}  // namespace detail

using detail::Acc;
using detail::Clock;
using detail::FrameRecord;
using detail::Keyframe;
using detail::KeyframePtr;
using detail::MappingJob;
using detail::MsSince;
using detail::ThreadCpuMs;

// How long a new keyframe has been due on a frame's keyframe (FrameHealth::keyframe_overdue_*).
struct KeyframeOverdue {
  int frames = 0;
  float s = 0;
};

struct SlamSystem::Impl {
  Impl(const PinholeCamera& cam, const Options& opt, Observer* obs)
      : camera(cam),
        options(opt),
        observer(obs),
        mapping_queue(static_cast<size_t>(opt.mapping_queue_capacity)),
        constraint_queue(1000),
        optimization_queue(1) {
    options.Validate();
    camera.Validate(kPyramidLevels);
  }

  // ---- configuration
  PinholeCamera camera;
  Options options;
  Observer* observer;
  std::vector<MappingExtension*> extensions;

  // ---- tracking state (caller thread only)
  int next_frame_id = 0;
  bool initialized = false;
  bool lost = false;
  int last_kf = -1;
  SE3 last_kf_from_frame;
  SE3 last_motion;            // frame_from_previous, for the optional motion model
  bool kf_requested = false;  // waiting for the mapping to switch
  int requested_at_kf = -1;
  std::atomic<bool> lost_flag{false};
  int dropped_since_tracked = 0;  // frames the caller skipped since the last recorded one
  SE3 last_step;                  // prev_from_frame of the last tracked frame (real-time gaps)
  double last_track_t = 0, last_step_dt = 0;
  double last_speed = 0;                 // world units / s of the last tracked step (relocalisation reach)
  std::vector<float> tracked_residuals;  // of every tracked frame (relocalisation's quality bar)
  int reloc_kf = -1;                     // keyframe of the last relocalisation, until tracking leaves it
  int due_kf = -1, due_frames = 0;       // keyframe selection found a new keyframe due on due_kf ...
  double due_t = 0;                      // ... since this frame time (FrameHealth::keyframe_overdue_*)

  // ---- shared: current keyframe (written by mapping, read by tracking)
  mutable std::mutex current_mutex;
  KeyframePtr current;
  std::shared_ptr<const TrackingReference> current_ref;
  int current_mapped = 0;

  // ---- shared: keyframes + graph
  mutable std::mutex graph_mutex;
  std::vector<KeyframePtr> keyframes;
  PoseGraph graph;

  // ---- shared: trajectory
  mutable std::mutex traj_mutex;
  std::vector<FrameRecord> records;

  // ---- mapping thread only
  std::unique_ptr<DepthMap> depth_map;
  int map_kf = -1;

  // ---- timing
  mutable std::mutex timing_mutex;
  Acc t_track, t_map, t_create, t_finalize, t_constraint, t_opt, t_frame, c_track, c_map;
  double wait_tracking_ms = 0, wait_mapping_ms = 0;
  TimingStats counts;
  std::vector<ConstraintAttempt> constraint_log;  // every pair the constraint search looked at

  // ---- threads
  BoundedQueue<MappingJob> mapping_queue;
  BoundedQueue<int> constraint_queue;    // finalised keyframe ids
  BoundedQueue<int> optimization_queue;  // "graph changed" tokens (coalesced)
  std::thread mapping_thread, constraint_thread, optimization_thread;
  // Real-time mapping priority (Options::realtime_boost_overdue_frames), set by tracking.
  std::atomic<int> mapping_tid{0};
  int caller_nice = 0, worker_nice = 0;
  bool mapping_boosted = false;  // tracking thread only; the count is in `counts`
  void BoostMapping(bool on);
  std::mutex mapped_mutex;
  std::condition_variable mapped_cv;
  int jobs_pushed = 0, jobs_done = 0;
  bool finished = false;
  // Offline: the caller has waited for the mapping, nothing else touches the map or graph.
  bool offline() const { return options.threaded && options.block_until_mapped; }
  bool realtime() const { return options.threaded && !options.block_until_mapped; }
  std::mutex error_mutex;
  std::exception_ptr thread_error;

  void StartThreads();

  template <typename F>
  void Guard(F&& f) {
    try {
      f();
    } catch (...) {
      spdlog::error("lsdslam: worker thread failed");
      std::lock_guard lock(error_mutex);
      if (!thread_error) thread_error = std::current_exception();
      mapping_queue.Stop();
      constraint_queue.Stop();
      optimization_queue.Stop();
    }
  }
  void RethrowWorkerError() {
    std::lock_guard lock(error_mutex);
    if (thread_error) std::rethrow_exception(thread_error);
  }

  Sim3 KfPose(int id) const {  // graph_mutex held by caller
    return graph.Pose(id);
  }
  Sim3 KfPoseLocked(int id) const {
    std::lock_guard lock(graph_mutex);
    return graph.Pose(id);
  }

  // ------------------------------------------------------------------ tracking
  void Track(const FrameInput& in);
  FrameHealth Record(const FramePtr& f, int kf_id, const SE3& kf_from_frame, bool is_lost, const TrackingResult& res,
                     const TrackingReference* ref = nullptr, bool relocalized = false, KeyframeOverdue overdue = {});
  // Sets job->first_pass_degraded / degraded from the frame's health (the rules of AssessHealth
  // that tracking can apply as it goes).
  void MarkDegraded(const FrameHealth& h, const Keyframe& kf, MappingJob* job);
  void TryRelocalize(const FramePtr& frame, Clock::time_point t0);

  template <typename F>
  void AddTiming(Acc* acc, double ms, F&& count) {
    std::lock_guard lock(timing_mutex);
    acc->Add(ms);
    count(counts);
  }

  void Submit(MappingJob job);
  void WaitMapped();
  void Initialize(const FramePtr& frame);
  void NotifyKeyframe(KeyframeEvent::Kind kind, const KeyframePtr& kf);

  // ------------------------------------------------------------------ mapping
  void MappingLoop();
  void PublishCurrent(const KeyframePtr& kf, bool reset_count);
  // The tracking reference of kf's depth (with the right-view check when the right view is on).
  std::shared_ptr<const TrackingReference> MakeRef(Keyframe& kf, const DepthLevels& depth);

  KeyframePtr GetKf(int id) const {
    std::lock_guard lock(graph_mutex);
    return keyframes.at(static_cast<size_t>(id));
  }

  void FinalizeCurrent();
  void ProcessMappingJob(const MappingJob& job);
  // Real time: the jobs queued since the last iteration, oldest first. Relocalisation switches
  // are all honoured; otherwise only the newest frame is mapped, and a keyframe request is
  // served by the newest frame tracked on the requesting keyframe (as upstream's
  // latestTrackedFrame). The rest are counted in frames_not_mapped.
  void ProcessRealtimeBatch(std::vector<MappingJob>& jobs);
  // Makes a deferred measurement (Frame::measure) of a frame the mapping is about to use.
  static void PrepareForMapping(Frame& f);

  // Keyframe re-activation: an existing keyframe close to the frame that tracks well.
  int FindReactivation(const MappingJob& job, Sim3* world_from_frame_out, TrackingResult* best_res);
  void Reactivate(int id);
  void SwitchKeyframe(const MappingJob& job);

  // Information of Z = A * X for a left-perturbed X with Hessian H: Ad_A^-T H Ad_A^-1, plus
  // `scale_info` on log-scale (an SE(3) tracking does not measure scale).
  static Matrix7d EdgeInformation(const Matrix7d& H, const Sim3& A, double scale_info);

  // Loop edge from a re-activation: the frame was tracked on both the current keyframe y and
  // the re-activated keyframe x. The scale ratio is taken from the graph (weakly weighted).
  void AddReactivationEdge(int y, int x, const MappingFrame& mf, const TrackingResult& on_x, bool degraded);

  // ------------------------------------------------------------------ constraints
  void ConstraintLoop();

  // Reciprocal test between keyframes a (new) and b. Adds an edge b -> a on success; *at gets
  // the outcome (ConstraintAttempt; `at->window` selects the keyframe-window settings).
  bool TestConstraint(const KeyframePtr& a, const KeyframePtr& b, bool parent_edge, ConstraintAttempt* at);
  void FindConstraints(int id);

  // ------------------------------------------------------------------ optimisation
  void OptimizationLoop();
  void RunOptimization(int iterations, int max_chunks);
  void Finish();
};

}  // namespace serdp::lsdslam
