#include "lsdslam/slam_system.h"

#include <spdlog/spdlog.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <sstream>
#include <thread>
#include <variant>

#include "core/bounded_queue.h"
#include "core/error.h"
#include "lsdslam/tracker.h"

namespace serdp::lsdslam {

namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }
double ThreadCpuMs() {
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
  std::atomic<bool> finalized{false};
};
using KeyframePtr = std::shared_ptr<Keyframe>;

struct FrameRecord {
  int frame_id;
  double t;
  int kf;
  SE3 kf_from_frame;
  bool lost;
};

struct MappingJob {
  MappingFrame mf;
  int kf_id = -1;              // keyframe the frame was tracked against
  bool make_keyframe = false;  // switch keyframe at this frame
  int reactivate_kf = -1;      // relocalisation: switch to this keyframe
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

}  // namespace

std::string TimingStats::Summary() const {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(2);
  os << "frame build " << frame_build_ms << " ms, tracking " << tracking_ms << " ms/frame (cpu " << tracking_cpu_ms
     << ", " << tracked_frames << "), mapping " << mapping_ms << " ms/update (cpu " << mapping_cpu_ms << ", "
     << mapping_updates << "), keyframe create " << keyframe_create_ms << " ms (" << keyframes_created
     << ", reactivated " << keyframes_reactivated << "), finalize " << keyframe_finalize_ms << " ms, constraint search "
     << constraint_search_ms << " ms (" << constraint_searches << ", edges " << constraints_added << "), optimization "
     << optimization_ms << " ms (" << optimizations << "), lost " << frames_lost << ", relocalized " << relocalizations
     << ", not mapped " << frames_not_mapped;
  return os.str();
}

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
  TimingStats counts;

  // ---- threads
  BoundedQueue<MappingJob> mapping_queue;
  BoundedQueue<int> constraint_queue;    // finalised keyframe ids
  BoundedQueue<int> optimization_queue;  // "graph changed" tokens (coalesced)
  std::thread mapping_thread, constraint_thread, optimization_thread;
  std::mutex mapped_mutex;
  std::condition_variable mapped_cv;
  int jobs_pushed = 0, jobs_done = 0;
  bool finished = false;
  std::mutex error_mutex;
  std::exception_ptr thread_error;

  void StartThreads() {
    if (!options.threaded) return;
    mapping_thread = std::thread([this] { Guard([this] { MappingLoop(); }); });
    if (options.do_slam) {
      constraint_thread = std::thread([this] { Guard([this] { ConstraintLoop(); }); });
      optimization_thread = std::thread([this] { Guard([this] { OptimizationLoop(); }); });
    }
  }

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
  void Track(const FrameInput& in) {
    const auto tf = Clock::now();
    auto frame = std::make_shared<Frame>(next_frame_id++, in.timestamp, camera, in.image);
    {
      const double ms = MsSince(tf);
      std::lock_guard lock(timing_mutex);
      t_frame.Add(ms);
    }
    frame->right_image = in.right;
    frame->measurements = in.measurements;
    if (!initialized) {
      Initialize(frame);
      return;
    }
    const auto t0 = Clock::now();
    const double c0 = ThreadCpuMs();
    KeyframePtr kf;
    std::shared_ptr<const TrackingReference> ref;
    int mapped;
    {
      std::lock_guard lock(current_mutex);
      kf = current;
      ref = current_ref;
      mapped = current_mapped;
    }
    if (kf->id != requested_at_kf) kf_requested = false;

    if (lost) {
      TryRelocalize(frame, t0);
      return;
    }
    // Initial guess: last frame's pose expressed relative to the current keyframe.
    SE3 kf_from_frame_guess = last_kf_from_frame;
    if (last_kf != kf->id) {
      std::lock_guard lock(graph_mutex);
      const Sim3 k = KfPose(kf->id).Inverse() * KfPose(last_kf) * Sim3(last_kf_from_frame);
      kf_from_frame_guess = k.Rigid();
    }
    if (options.use_motion_model) kf_from_frame_guess = kf_from_frame_guess * last_motion.Inverse();
    const TrackingResult res =
        TrackSE3(*ref, *frame, kf_from_frame_guess.Inverse(), options,
                 AlignmentLevels{options.tracking_coarsest_level, options.tracking_finest_level});
    const SE3 frame_from_kf = res.target_from_ref.Rigid();
    int nkf;
    {
      std::lock_guard lock(graph_mutex);
      nkf = static_cast<int>(keyframes.size());
    }
    const bool now_lost = res.diverged || (!res.good && nkf > options.initialization_phase_count);
    if (now_lost) {
      spdlog::warn("lsdslam: tracking lost at frame {} (good {:.2f}, good/all {:.3f}{})", frame->id(),
                   res.good_per_good_bad, res.good_per_all, res.diverged ? ", diverged" : "");
      lost = true;
      lost_flag = true;
      Record(frame, kf->id, kf_from_frame_guess, true, res);
      AddTiming(&t_track, MsSince(t0), [](TimingStats& c) { ++c.frames_lost; });
      return;
    }
    const SE3 kf_from_frame = frame_from_kf.Inverse();
    last_motion = (kf_from_frame_guess.Inverse() * kf_from_frame);
    last_kf = kf->id;
    last_kf_from_frame = kf_from_frame;
    Record(frame, kf->id, kf_from_frame, false, res);

    // Keyframe selection (scale-free: translation relative to the mean scene depth).
    bool make_kf = false;
    if (!kf_requested && mapped >= options.min_num_mapped) {
      const double dist = (kf_from_frame.translation() * ref->mean_idepth).norm();
      const double score =
          dist * dist * options.kf_dist_weight * options.kf_dist_weight +
          (1.0 - res.point_usage) * (1.0 - res.point_usage) * options.kf_usage_weight * options.kf_usage_weight;
      double min_val = std::min(0.2 + 0.8 * nkf / 5.0, 1.0);
      if (nkf < 5) min_val *= 0.7;
      if (score > min_val) {
        make_kf = true;
        kf_requested = true;
        requested_at_kf = kf->id;
      }
    }
    AddTiming(&t_track, MsSince(t0), [](TimingStats& c) { ++c.tracked_frames; });
    AddTiming(&c_track, ThreadCpuMs() - c0, [](TimingStats&) {});
    MappingJob job;
    job.mf = MappingFrame{frame, frame_from_kf, res.bad_level1, res.mean_residual, res.hessian};
    job.kf_id = kf->id;
    job.make_keyframe = make_kf;
    Submit(std::move(job));
  }

  void Record(const FramePtr& f, int kf_id, const SE3& kf_from_frame, bool is_lost, const TrackingResult& res) {
    {
      std::lock_guard lock(traj_mutex);
      records.push_back({f->id(), f->timestamp(), kf_id, kf_from_frame, is_lost});
    }
    if (observer) {
      TrackedFrameEvent ev;
      ev.frame_id = f->id();
      ev.timestamp = f->timestamp();
      ev.keyframe_id = kf_id;
      ev.world_from_frame = (KfPoseLocked(kf_id) * Sim3(kf_from_frame)).Rigid();
      ev.good = res.good;
      ev.lost = is_lost;
      ev.good_per_good_bad = res.good_per_good_bad;
      ev.point_usage = res.point_usage;
      observer->OnTrackedFrame(ev);
    }
  }

  void TryRelocalize(const FramePtr& frame, Clock::time_point t0) {
    // Try keyframes nearest to the last known keyframe first, from the identity guess.
    std::vector<KeyframePtr> cands;
    {
      std::lock_guard lock(graph_mutex);
      for (const auto& k : keyframes)
        if (k->finalized) cands.push_back(k);
      const Sim3 last = KfPose(last_kf);
      std::sort(cands.begin(), cands.end(), [&](const KeyframePtr& a, const KeyframePtr& b) {
        return (KfPose(a->id).translation() - last.translation()).norm() <
               (KfPose(b->id).translation() - last.translation()).norm();
      });
    }
    const int n = std::min<int>(static_cast<int>(cands.size()), options.relocalization_candidates_per_frame);
    for (int i = 0; i < n; ++i) {
      const KeyframePtr& c = cands[i];
      std::shared_ptr<const TrackingReference> ref;
      {
        std::lock_guard lock(current_mutex);
        ref = c->ref;
      }
      const TrackingResult res =
          TrackSE3(*ref, *frame, SE3(), options,
                   AlignmentLevels{options.tracking_coarsest_level, options.tracking_finest_level});
      if (res.diverged || !res.good || res.good_per_good_bad < options.relocalization_th) continue;
      spdlog::info("lsdslam: relocalized frame {} on keyframe {}", frame->id(), c->id);
      lost = false;
      lost_flag = false;
      const SE3 kf_from_frame = res.target_from_ref.Rigid().Inverse();
      last_kf = c->id;
      last_kf_from_frame = kf_from_frame;
      Record(frame, c->id, kf_from_frame, false, res);
      AddTiming(&t_track, MsSince(t0), [](TimingStats& s) {
        ++s.tracked_frames;
        ++s.relocalizations;
      });
      MappingJob job;
      job.mf = MappingFrame{frame, res.target_from_ref.Rigid(), res.bad_level1, res.mean_residual, res.hessian};
      job.kf_id = c->id;
      job.reactivate_kf = c->id;
      kf_requested = true;
      requested_at_kf = -2;
      Submit(std::move(job));
      return;
    }
    TrackingResult none;
    Record(frame, last_kf, last_kf_from_frame, true, none);
    AddTiming(&t_track, MsSince(t0), [](TimingStats& s) { ++s.frames_lost; });
  }

  template <typename F>
  void AddTiming(Acc* acc, double ms, F&& count) {
    std::lock_guard lock(timing_mutex);
    acc->Add(ms);
    count(counts);
  }

  void Submit(MappingJob job) {
    if (!options.threaded) {
      ProcessMappingJob(job);
      return;
    }
    {
      std::lock_guard lock(mapped_mutex);
      ++jobs_pushed;
    }
    if (!mapping_queue.Push(std::move(job))) {
      RethrowWorkerError();
      throw Error("lsdslam: mapping queue stopped");
    }
    if (options.block_until_mapped) WaitMapped();
  }

  void WaitMapped() {
    std::unique_lock lock(mapped_mutex);
    mapped_cv.wait(lock, [&] { return jobs_done >= jobs_pushed || mapping_queue.stopped(); });
  }

  void Initialize(const FramePtr& frame) {
    depth_map = std::make_unique<DepthMap>(camera, options);
    if (frame->measurements) {
      depth_map->InitializeFromDepth(frame, frame->measurements->idepth, frame->measurements->var);
    } else {
      depth_map->InitializeRandom(frame);
    }
    for (auto* e : extensions) e->OnNewKeyframe(*depth_map, *frame);
    depth_map->WriteToKeyframe();
    auto kf = std::make_shared<Keyframe>();
    kf->id = 0;
    kf->frame = frame;
    kf->depth = frame->depth();
    kf->ref = MakeTrackingReference(*frame, *kf->depth);
    {
      std::lock_guard lock(graph_mutex);
      keyframes.push_back(kf);
      graph.AddVertex(0, Sim3(), true);
    }
    {
      std::lock_guard lock(current_mutex);
      current = kf;
      current_ref = kf->ref;
      current_mapped = 0;
    }
    map_kf = 0;
    initialized = true;
    last_kf = 0;
    last_kf_from_frame = SE3();
    TrackingResult ok;
    ok.good = true;
    Record(frame, 0, SE3(), false, ok);
    {
      std::lock_guard lock(timing_mutex);
      ++counts.keyframes_created;
    }
    NotifyKeyframe(KeyframeEvent::Kind::kCreated, kf);
    StartThreads();
  }

  void NotifyKeyframe(KeyframeEvent::Kind kind, const KeyframePtr& kf) {
    if (!observer) return;
    KeyframeEvent ev;
    ev.kind = kind;
    ev.pose = KeyframePose{kf->id, kf->frame->id(), kf->frame->timestamp(), KfPoseLocked(kf->id)};
    const auto d = kf->frame->depth();
    ev.num_valid_points = d ? d->num_valid0 : 0;
    observer->OnKeyframe(ev);
  }

  // ------------------------------------------------------------------ mapping
  void MappingLoop() {
    while (auto job = mapping_queue.Pop()) {
      ProcessMappingJob(*job);
      {
        std::lock_guard lock(mapped_mutex);
        ++jobs_done;
      }
      mapped_cv.notify_all();
    }
    mapped_cv.notify_all();
  }

  void PublishCurrent(const KeyframePtr& kf, bool reset_count) {
    auto ref = MakeTrackingReference(*kf->frame, *kf->frame->depth());
    std::lock_guard lock(current_mutex);
    kf->ref = ref;
    kf->depth = kf->frame->depth();
    current = kf;
    current_ref = ref;
    current_mapped = reset_count ? 0 : current_mapped + 1;
  }

  KeyframePtr GetKf(int id) const {
    std::lock_guard lock(graph_mutex);
    return keyframes.at(static_cast<size_t>(id));
  }

  void FinalizeCurrent() {
    const auto t0 = Clock::now();
    depth_map->Finalize();
    KeyframePtr kf = GetKf(map_kf);
    auto depth = kf->frame->depth();
    auto ref = MakeTrackingReference(*kf->frame, *depth);
    {
      std::lock_guard lock(current_mutex);
      kf->saved = depth_map->hypotheses();
      kf->depth = depth;
      kf->ref = ref;
      kf->finalized = true;
    }
    AddTiming(&t_finalize, MsSince(t0), [](TimingStats&) {});
    NotifyKeyframe(KeyframeEvent::Kind::kFinalized, kf);
    if (options.do_slam) {
      if (options.threaded) {
        constraint_queue.Push(kf->id);
      } else {
        FindConstraints(kf->id);
        RunOptimization(options.opt_iterations_per_run, 3);
      }
    }
  }

  void ProcessMappingJob(const MappingJob& job) {
    if (job.reactivate_kf >= 0) {
      if (job.reactivate_kf != map_kf) {
        FinalizeCurrent();
        Reactivate(job.reactivate_kf);
      }
      return;
    }
    if (job.kf_id != map_kf) {
      // Tracked against a keyframe that has been left meanwhile: its depth can no longer be fused.
      std::lock_guard lock(timing_mutex);
      ++counts.frames_not_mapped;
      return;
    }
    if (job.make_keyframe) {
      SwitchKeyframe(job);
      return;
    }
    const auto t0 = Clock::now();
    const double c0 = ThreadCpuMs();
    depth_map->Update({job.mf});
    for (auto* e : extensions) e->OnFrameMapped(*depth_map, job.mf);
    if (!extensions.empty()) depth_map->WriteToKeyframe();
    KeyframePtr kf = GetKf(map_kf);
    PublishCurrent(kf, false);
    AddTiming(&t_map, MsSince(t0), [](TimingStats& c) { ++c.mapping_updates; });
    AddTiming(&c_map, ThreadCpuMs() - c0, [](TimingStats&) {});
    NotifyKeyframe(KeyframeEvent::Kind::kUpdated, kf);
  }

  // Keyframe re-activation: an existing keyframe close to the frame that tracks well.
  int FindReactivation(const MappingJob& job, Sim3* world_from_frame_out, TrackingResult* best_res) {
    Sim3 world_from_frame;
    std::vector<KeyframePtr> cands;
    {
      std::lock_guard lock(graph_mutex);
      world_from_frame = KfPose(map_kf) * Sim3(job.mf.frame_from_kf.Inverse());
      for (const auto& k : keyframes)
        if (k->id != map_kf && k->finalized) cands.push_back(k);
    }
    *world_from_frame_out = world_from_frame;
    const double fov = 2.0 * std::atan(0.5 * camera.width / camera.fx);
    int best = -1;
    double best_score = 1e30;
    for (const auto& c : cands) {
      Sim3 c_from_frame;
      {
        std::lock_guard lock(graph_mutex);
        c_from_frame = KfPose(c->id).Inverse() * world_from_frame;
      }
      std::shared_ptr<const TrackingReference> ref;
      {
        std::lock_guard lock(current_mutex);
        ref = c->ref;
      }
      const double dist = (c_from_frame.translation() * ref->mean_idepth).norm();
      const double angle = c_from_frame.quaternion().angularDistance(Eigen::Quaterniond::Identity());
      if (dist * dist * options.kf_dist_weight * options.kf_dist_weight > options.close_candidate_dist2 ||
          angle > 0.75 * fov)
        continue;
      const SE3 guess = c_from_frame.Rigid().Inverse();
      const TrackingResult res =
          TrackSE3(*ref, *job.mf.frame, guess, options,
                   AlignmentLevels{options.tracking_coarsest_level, options.tracking_finest_level});
      if (res.diverged || res.good_per_good_bad < options.relocalization_th) continue;
      const SE3 frame_from_c = res.target_from_ref.Rigid();
      if ((frame_from_c.translation() - guess.translation()).norm() * ref->mean_idepth >
          options.reactivation_max_pose_diff)
        continue;
      const double d2 = (frame_from_c.Inverse().translation() * ref->mean_idepth).squaredNorm();
      const double score =
          d2 * options.kf_dist_weight * options.kf_dist_weight +
          (1 - res.point_usage) * (1 - res.point_usage) * options.kf_usage_weight * options.kf_usage_weight;
      if (score < best_score) {
        best_score = score;
        best = c->id;
        *best_res = res;
      }
    }
    int nkf;
    {
      std::lock_guard lock(graph_mutex);
      nkf = static_cast<int>(keyframes.size());
    }
    double min_val = std::min(0.2 + 0.8 * nkf / 5.0, 1.0);
    if (nkf < 5) min_val *= 0.7;
    return best_score < min_val ? best : -1;
  }

  void Reactivate(int id) {
    const auto t0 = Clock::now();
    KeyframePtr kf = GetKf(id);
    std::vector<DepthHypothesis> saved;
    {
      std::lock_guard lock(current_mutex);
      saved = kf->saved;
    }
    depth_map->Restore(kf->frame, std::move(saved));
    map_kf = id;
    PublishCurrent(kf, true);
    AddTiming(&t_create, MsSince(t0), [](TimingStats& c) { ++c.keyframes_reactivated; });
    spdlog::debug("lsdslam: re-activated keyframe {}", id);
    NotifyKeyframe(KeyframeEvent::Kind::kReactivated, kf);
  }

  void SwitchKeyframe(const MappingJob& job) {
    FinalizeCurrent();
    const auto t0 = Clock::now();
    if (options.do_kf_reactivation) {
      Sim3 wf;
      TrackingResult rr;
      const int r = FindReactivation(job, &wf, &rr);
      if (r >= 0) {
        AddReactivationEdge(map_kf, r, job.mf, rr);
        Reactivate(r);
        return;
      }
    }
    const int parent = map_kf;
    auto new_map = std::make_unique<DepthMap>(camera, options);
    const float factor = new_map->PropagateFrom(*depth_map, job.mf.frame, job.mf.frame_from_kf, job.mf.bad_level1);
    if (job.mf.frame->measurements) {
      new_map->FuseMeasurementImage(*job.mf.frame->measurements, camera, SE3());
      new_map->Regularize(false);
    }
    for (auto* e : extensions) e->OnNewKeyframe(*new_map, *job.mf.frame);
    new_map->WriteToKeyframe();
    depth_map = std::move(new_map);
    auto kf = std::make_shared<Keyframe>();
    kf->frame = job.mf.frame;
    kf->parent = parent;
    {
      std::lock_guard lock(graph_mutex);
      kf->id = static_cast<int>(keyframes.size());
      // world_from_new = world_from_parent * parent_from_new * scale(factor).
      const Sim3 pose = KfPose(parent) * Sim3(job.mf.frame_from_kf.Inverse()) *
                        Sim3(Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero(), factor);
      keyframes.push_back(kf);
      graph.AddVertex(kf->id, pose, false);
      // Provisional odometry edge; the constraint search adds the Sim(3)-tracked one.
      PoseGraphEdge e;
      e.from = parent;
      e.to = kf->id;
      e.from_from_to = KfPose(parent).Inverse() * pose;
      e.information = EdgeInformation(job.mf.tracking_hessian, Sim3(job.mf.frame_from_kf.Inverse()), 1e6);
      e.odometry = true;
      graph.AddEdge(e);
    }
    map_kf = kf->id;
    PublishCurrent(kf, true);
    AddTiming(&t_create, MsSince(t0), [](TimingStats& c) { ++c.keyframes_created; });
    NotifyKeyframe(KeyframeEvent::Kind::kCreated, kf);
  }

  // Information of Z = A * X for a left-perturbed X with Hessian H: Ad_A^-T H Ad_A^-1, plus
  // `scale_info` on log-scale (an SE(3) tracking does not measure scale).
  static Matrix7d EdgeInformation(const Matrix7d& H, const Sim3& A, double scale_info) {
    Matrix7d h = H;
    h.row(6).setZero();
    h.col(6).setZero();
    const Matrix7d ad_inv = A.Inverse().Adjoint();
    Matrix7d info = ad_inv.transpose() * h * ad_inv;
    info(6, 6) += scale_info;
    return 0.5 * (info + info.transpose());
  }

  // Loop edge from a re-activation: the frame was tracked on both the current keyframe y and
  // the re-activated keyframe x. The scale ratio is taken from the graph (weakly weighted).
  void AddReactivationEdge(int y, int x, const MappingFrame& mf, const TrackingResult& on_x) {
    std::lock_guard lock(graph_mutex);
    const double ratio = KfPose(x).scale() / KfPose(y).scale();
    const Sim3 A =
        Sim3(mf.frame_from_kf.Inverse()) * Sim3(Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero(), ratio);
    PoseGraphEdge e;
    e.from = y;
    e.to = x;
    e.from_from_to = A * Sim3(on_x.target_from_ref.Rigid());
    e.information = EdgeInformation(on_x.hessian, A, 1e2);
    graph.AddEdge(e);
    std::lock_guard tl(timing_mutex);
    ++counts.constraints_added;
  }

  // ------------------------------------------------------------------ constraints
  void ConstraintLoop() {
    while (auto id = constraint_queue.Pop()) {
      FindConstraints(*id);
      optimization_queue.TryPush(1);  // coalesced: one pending token is enough
    }
  }

  // Reciprocal Sim(3) test between keyframes a (new) and b. Adds an edge b -> a on success.
  bool TestConstraint(const KeyframePtr& a, const KeyframePtr& b, bool parent_edge) {
    Sim3 b_from_a;
    {
      std::lock_guard lock(graph_mutex);
      b_from_a = KfPose(b->id).Inverse() * KfPose(a->id);
    }
    std::shared_ptr<const TrackingReference> ra, rb;
    std::shared_ptr<const DepthLevels> da, db;
    {
      std::lock_guard lock(current_mutex);
      ra = a->ref;
      rb = b->ref;
      da = a->depth;
      db = b->depth;
    }
    if (!ra || !rb || !da || !db) return false;
    const double strict = parent_edge ? 100.0 : options.loop_closure_strictness;
    const AlignmentLevels lv{options.constraint_search_level_coarse, options.constraint_search_level_fine};
    const TrackingResult ab = TrackSim3(*ra, *b->frame, *db, b_from_a, options, lv);  // b_from_a
    if (ab.diverged || ab.good_per_good_bad < 0.5f) {
      spdlog::debug("lsdslam: constraint {}-{} rejected (a->b diverged {}, good {:.2f})", a->id, b->id, ab.diverged,
                    ab.good_per_good_bad);
      return false;
    }
    const TrackingResult ba = TrackSim3(*rb, *a->frame, *da, b_from_a.Inverse(), options, lv);  // a_from_b
    if (ba.diverged || ba.good_per_good_bad < 0.5f) {
      spdlog::debug("lsdslam: constraint {}-{} rejected (b->a diverged {}, good {:.2f})", a->id, b->id, ba.diverged,
                    ba.good_per_good_bad);
      return false;
    }
    // Reciprocal consistency: b_from_a * a_from_b should be identity.
    const Vector7d e = (ab.target_from_ref * ba.target_from_ref).Log();
    const double maha = ReciprocalMahalanobis(ab, ba);
    if (!(maha < 6000.0 * strict)) {
      spdlog::debug("lsdslam: constraint {}-{} rejected (reciprocal {:.1f}; |v| {:.4f} |w| {:.4f} sigma {:.4f})", a->id,
                    b->id, maha, e.head<3>().norm(), e.segment<3>(3).norm(), e(6));
      return false;
    }
    PoseGraphEdge edge;
    edge.from = b->id;
    edge.to = a->id;
    edge.from_from_to = ab.target_from_ref;
    edge.information = ab.hessian;
    if (options.pose_graph_scale_fixed) edge.from_from_to.setScale(1.0);
    {
      std::lock_guard lock(graph_mutex);
      graph.AddEdge(edge);
    }
    std::lock_guard lock(timing_mutex);
    ++counts.constraints_added;
    return true;
  }

  void FindConstraints(int id) {
    const auto t0 = Clock::now();
    KeyframePtr a = GetKf(id);
    float a_mean_idepth = 1.f;
    {
      std::lock_guard lock(current_mutex);
      if (a->ref) a_mean_idepth = a->ref->mean_idepth;
    }
    std::vector<std::pair<double, KeyframePtr>> cands;
    {
      std::lock_guard lock(graph_mutex);
      const Sim3 wa = KfPose(id);
      const double fov = 2.0 * std::atan(0.5 * camera.width / camera.fx);
      for (const auto& b : keyframes) {
        if (b->id == id || !b->finalized || b->id == a->parent) continue;
        bool connected = false;
        for (const auto& e : graph.edges())
          if (!e.odometry && ((e.from == id && e.to == b->id) || (e.from == b->id && e.to == id))) connected = true;
        if (connected) continue;
        const Sim3 a_from_b = wa.Inverse() * KfPose(b->id);
        const double d = a_from_b.translation().norm() * a_mean_idepth;
        const double angle = a_from_b.quaternion().angularDistance(Eigen::Quaterniond::Identity());
        if (d * d * options.kf_dist_weight * options.kf_dist_weight < options.close_candidate_dist2 && angle < fov)
          cands.push_back({d, b});
      }
    }
    std::sort(cands.begin(), cands.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
    if (static_cast<int>(cands.size()) > options.max_loop_closure_candidates)
      cands.resize(static_cast<size_t>(options.max_loop_closure_candidates));
    // The parent is tied by the odometry edge (SE(3) tracking Hessian); search loops only.
    for (const auto& [d, b] : cands) TestConstraint(a, b, false);
    AddTiming(&t_constraint, MsSince(t0), [](TimingStats& c) { ++c.constraint_searches; });
  }

  // ------------------------------------------------------------------ optimisation
  void OptimizationLoop() {
    while (optimization_queue.Pop()) RunOptimization(options.opt_iterations_per_run, 20);
  }

  void RunOptimization(int iterations, int max_chunks) {
    const auto t0 = Clock::now();
    PoseGraph copy;
    {
      std::lock_guard lock(graph_mutex);
      copy = graph;
    }
    PoseGraphOptions po;
    po.scale_fixed = options.pose_graph_scale_fixed;
    po.max_iterations = iterations;
    po.huber_delta = 5.0 * std::sqrt(6000.0 * options.loop_closure_strictness);
    for (int c = 0; c < max_chunks; ++c)
      if (copy.Optimize(po) < options.opt_min_change) break;
    std::vector<KeyframePose> poses;
    {
      std::lock_guard lock(graph_mutex);
      for (int vid : copy.VertexIds()) graph.SetPose(vid, copy.Pose(vid));
      for (const auto& k : keyframes)
        poses.push_back(KeyframePose{k->id, k->frame->id(), k->frame->timestamp(), graph.Pose(k->id)});
    }
    AddTiming(&t_opt, MsSince(t0), [](TimingStats& s) { ++s.optimizations; });
    if (observer) observer->OnGraphUpdated(poses);
  }

  void Finish() {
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
};

SlamSystem::SlamSystem(const PinholeCamera& camera, const Options& options, Observer* observer)
    : impl_(std::make_unique<Impl>(camera, options, observer)) {}

SlamSystem::~SlamSystem() {
  try {
    impl_->Finish();
  } catch (const std::exception& e) {
    spdlog::error("lsdslam: error while shutting down: {}", e.what());
  }
}

void SlamSystem::AddMappingExtension(MappingExtension* e) {
  SERDP_CHECK_ARG(!impl_->initialized, "AddMappingExtension must be called before the first frame");
  impl_->extensions.push_back(e);
}

void SlamSystem::TrackFrame(const FrameInput& input) {
  SERDP_CHECK_ARG(!impl_->finished, "TrackFrame after Finish");
  impl_->RethrowWorkerError();
  impl_->Track(input);
}

void SlamSystem::Finish() { impl_->Finish(); }

Trajectory SlamSystem::GetTrajectory() const {
  std::vector<FrameRecord> recs;
  {
    std::lock_guard lock(impl_->traj_mutex);
    recs = impl_->records;
  }
  Trajectory traj;
  std::lock_guard lock(impl_->graph_mutex);
  for (const auto& r : recs) {
    if (r.lost) continue;
    const Sim3 w = impl_->graph.Pose(r.kf) * Sim3(r.kf_from_frame);
    traj.push_back(StampedPose::From(r.t, w.Rigid().Isometry()));
  }
  return traj;
}

std::vector<KeyframePose> SlamSystem::GetKeyframePoses() const {
  std::lock_guard lock(impl_->graph_mutex);
  std::vector<KeyframePose> out;
  for (const auto& k : impl_->keyframes)
    out.push_back(KeyframePose{k->id, k->frame->id(), k->frame->timestamp(), impl_->graph.Pose(k->id)});
  return out;
}

std::vector<KeyframeDepthMap> SlamSystem::GetKeyframeDepthMaps() const {
  std::lock_guard lock(impl_->graph_mutex);
  std::vector<KeyframeDepthMap> out;
  for (const auto& k : impl_->keyframes) {
    auto d = k->frame->depth();
    if (!d) continue;
    out.push_back(KeyframeDepthMap{KeyframePose{k->id, k->frame->id(), k->frame->timestamp(), impl_->graph.Pose(k->id)},
                                   k->frame->camera(0), std::move(d)});
  }
  return out;
}

std::vector<PoseGraphEdge> SlamSystem::GetGraphEdges() const {
  std::lock_guard lock(impl_->graph_mutex);
  return impl_->graph.edges();
}

PointCloud SlamSystem::GetPointCloud() const {
  std::vector<std::shared_ptr<const DepthLevels>> depths;
  std::vector<KeyframeCloudInput> in;
  {
    std::lock_guard lock(impl_->graph_mutex);
    for (const auto& k : impl_->keyframes) {
      if (k->id < impl_->options.cloud_cut_first_n_kf) continue;
      auto d = k->frame->depth();
      if (!d) continue;
      depths.push_back(d);
      in.push_back(KeyframeCloudInput{k->frame.get(), d.get(), impl_->graph.Pose(k->id)});
    }
  }
  CloudOptions co;
  co.scaled_depth_var_th = impl_->options.cloud_scaled_depth_var_th;
  co.abs_depth_var_th = impl_->options.cloud_abs_depth_var_th;
  co.min_near_support = impl_->options.cloud_min_near_support;
  co.voxel_size = impl_->options.cloud_voxel_size;
  return FuseKeyframeClouds(in, co);
}

TimingStats SlamSystem::timing() const {
  std::lock_guard lock(impl_->timing_mutex);
  TimingStats t = impl_->counts;
  t.tracking_ms = impl_->t_track.Mean();
  t.mapping_ms = impl_->t_map.Mean();
  t.keyframe_create_ms = impl_->t_create.Mean();
  t.keyframe_finalize_ms = impl_->t_finalize.Mean();
  t.constraint_search_ms = impl_->t_constraint.Mean();
  t.optimization_ms = impl_->t_opt.Mean();
  t.frame_build_ms = impl_->t_frame.Mean();
  t.tracking_cpu_ms = impl_->c_track.Mean();
  t.mapping_cpu_ms = impl_->c_map.Mean();
  return t;
}

const Options& SlamSystem::options() const { return impl_->options; }
bool SlamSystem::tracking_lost() const { return impl_->lost_flag; }
int SlamSystem::num_keyframes() const {
  std::lock_guard lock(impl_->graph_mutex);
  return static_cast<int>(impl_->keyframes.size());
}

}  // namespace serdp::lsdslam
