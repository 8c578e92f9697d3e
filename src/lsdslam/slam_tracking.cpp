// SlamSystem tracking stage (caller thread): SE(3) alignment on the current keyframe,
// keyframe selection and hand-over to the mapping stage.
#include "slam_system_impl.h"

namespace serdp::lsdslam {

void SlamSystem::Impl::Track(const FrameInput& in) {
  const auto tf = Clock::now();
  auto frame = std::make_shared<Frame>(next_frame_id++, in.timestamp, camera, in.image, in.tracking_image);
  frame->right_image = in.right;
  frame->right_tracking_image = in.right_tracking;
  if (initialized && options.tracking_right_baseline > 0 && !in.right.empty())
    frame->right_view = std::make_shared<const Frame>(frame->id(), in.timestamp, camera, frame->right_for_tracking());
  {
    const double ms = MsSince(tf);
    std::lock_guard lock(timing_mutex);
    t_frame.Add(ms);
  }
  frame->measurements = in.measurements;
  if (!in.measurements) frame->measure = in.measure;
  if (!initialized) {
    Initialize(frame);
    return;
  }
  if (offline()) {
    // Offline: track against the map that integrated every earlier frame (back-pressure).
    const auto tw = Clock::now();
    WaitMapped();
    const double ms = MsSince(tw);
    {
      std::lock_guard lock(timing_mutex);
      wait_tracking_ms += ms;
    }
    RethrowWorkerError();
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
  const SE3 kf_from_prev = kf_from_frame_guess;
  if (options.use_motion_model) {
    kf_from_frame_guess = kf_from_frame_guess * last_motion.Inverse();
  } else if (realtime() && dropped_since_tracked > 0 && last_step_dt > 0) {
    // Real time after skipped frames: the motion over the gap is several frames' worth; start
    // from the last step extrapolated at constant velocity instead of the last pose.
    const double ratio = (frame->timestamp() - last_track_t) / last_step_dt;
    kf_from_frame_guess = kf_from_prev * SE3::Exp(ratio * last_step.Log());
  }
  const TrackingResult res = TrackSE3(*ref, *frame, kf_from_frame_guess.Inverse(), options,
                                      AlignmentLevels{options.tracking_coarsest_level, options.tracking_finest_level});
  const SE3 frame_from_kf = res.target_from_ref.Rigid();
  int nkf;
  {
    std::lock_guard lock(graph_mutex);
    nkf = static_cast<int>(keyframes.size());
  }
  // Real time: a frame below the health thresholds (typically after a gap) is lost and starts
  // relocalisation rather than becoming a pose, and keyframe, reported as fine.
  const bool poor = realtime() && (res.mean_residual > options.health_max_residual ||
                                   res.good_per_good_bad < options.health_min_inlier_share);
  const bool now_lost = res.diverged || ((!res.good || poor) && nkf > options.initialization_phase_count);
  if (now_lost) {
    spdlog::warn("lsdslam: tracking lost at frame {} (good {:.2f}, good/all {:.3f}{})", frame->id(),
                 res.good_per_good_bad, res.good_per_all, res.diverged ? ", diverged" : "");
    lost = true;
    lost_flag = true;
    Record(frame, kf->id, kf_from_frame_guess, true, res, ref.get());
    AddTiming(&t_track, MsSince(t0), [](TimingStats& c) { ++c.frames_lost; });
    return;
  }
  const SE3 kf_from_frame = frame_from_kf.Inverse();
  last_motion = (kf_from_frame_guess.Inverse() * kf_from_frame);
  last_step = kf_from_prev.Inverse() * kf_from_frame;  // prev_from_frame
  last_step_dt = frame->timestamp() - last_track_t;
  if (last_step_dt > 0) last_speed = last_step.translation().norm() / last_step_dt;
  if (std::isfinite(res.mean_residual)) tracked_residuals.push_back(res.mean_residual);
  last_track_t = frame->timestamp();
  last_kf = kf->id;
  last_kf_from_frame = kf_from_frame;
  // Keyframe selection (scale-free: translation relative to the mean scene depth).
  const double dist = (kf_from_frame.translation() * ref->mean_idepth).norm();
  const double score =
      dist * dist * options.kf_dist_weight * options.kf_dist_weight +
      (1.0 - res.point_usage) * (1.0 - res.point_usage) * options.kf_usage_weight * options.kf_usage_weight;
  double min_val = std::min(0.2 + 0.8 * nkf / 5.0, 1.0);
  if (nkf < 5) min_val *= 0.7;
  if (score <= min_val) {
    due_kf = -1;
  } else if (due_kf != kf->id) {
    due_kf = kf->id;
    due_t = frame->timestamp();
    due_frames = 0;
  }
  const bool due = due_kf == kf->id;
  KeyframeOverdue overdue;
  if (due) overdue = {++due_frames, static_cast<float>(frame->timestamp() - due_t)};
  if (realtime() && options.realtime_boost_overdue_frames > 0)
    BoostMapping(overdue.frames > options.realtime_boost_overdue_frames);
  const FrameHealth health = Record(frame, kf->id, kf_from_frame, false, res, ref.get(), false, overdue);
  bool make_kf = false;
  // Real time: the mapping updates the keyframe a few times per second, not every frame.
  const int min_mapped = realtime() ? options.realtime_min_num_mapped : options.min_num_mapped;
  if (!kf_requested && mapped >= min_mapped) {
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
  MarkDegraded(health, *kf, &job);
  Submit(std::move(job));
}

void SlamSystem::Impl::MarkDegraded(const FrameHealth& h, const Keyframe& kf, MappingJob* job) {
  if (h.relocalized)
    reloc_kf = kf.id;
  else if (kf.id != reloc_kf)
    reloc_kf = -1;
  job->first_pass_degraded = FrameCriterion(h, options) || kf.id == reloc_kf ||
                             DepthRatioBad(kf.depth_ratio, options) || DepthCheckWeak(kf.depth_check_share, options);
  job->degraded = job->first_pass_degraded || kf.from_degraded_frame;
}

FrameHealth SlamSystem::Impl::Record(const FramePtr& f, int kf_id, const SE3& kf_from_frame, bool is_lost,
                                     const TrackingResult& res, const TrackingReference* ref, bool relocalized,
                                     KeyframeOverdue overdue) {
  FrameHealth h;
  h.frame_id = f->id();
  h.keyframe_id = kf_id;
  h.timestamp = f->timestamp();
  h.lost = is_lost;
  h.relocalized = relocalized;
  h.dropped_before = dropped_since_tracked;
  dropped_since_tracked = 0;
  h.keyframe_overdue_frames = overdue.frames;
  h.keyframe_overdue_s = overdue.s;
  if (ref) {  // no tracking result for the first frame and failed relocalisations
    const int lvl = options.tracking_finest_level;
    const PinholeCamera& c = f->camera(lvl);
    h.residual = res.mean_residual;
    h.inlier_share = res.good_per_good_bad;
    h.point_usage = res.point_usage;
    h.depth_coverage = static_cast<float>(ref->points[static_cast<size_t>(lvl)].size()) /
                       static_cast<float>(std::max(1, c.width * c.height));
  }
  {
    std::lock_guard lock(traj_mutex);
    records.push_back({f->id(), f->timestamp(), kf_id, kf_from_frame, is_lost, h});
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
  return h;
}

void SlamSystem::Impl::Submit(MappingJob job) {
  // The right view serves this frame's tracking only (memory; the mapping never reads it).
  job.mf.frame->right_view.reset();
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
}

void SlamSystem::Impl::WaitMapped() {
  std::unique_lock lock(mapped_mutex);
  mapped_cv.wait(lock, [&] { return jobs_done >= jobs_pushed || mapping_queue.stopped(); });
}

}  // namespace serdp::lsdslam
