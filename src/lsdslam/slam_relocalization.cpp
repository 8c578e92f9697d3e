// SlamSystem relocalisation after tracking loss: the frame is tracked on finalised
// keyframes nearest to the last known one.
#include "slam_system_impl.h"

namespace serdp::lsdslam {

void SlamSystem::Impl::TryRelocalize(const FramePtr& frame, Clock::time_point t0) {
  // Try keyframes nearest to the last known keyframe first, from the identity guess.
  std::vector<KeyframePtr> cands;
  Eigen::Vector3d last_position;
  double reach = 0;  // how far from the last tracked pose a relocalisation may put the camera
  {
    std::lock_guard lock(graph_mutex);
    for (const auto& k : keyframes)
      if (k->finalized) cands.push_back(k);
    const Sim3 last = KfPose(last_kf);
    last_position = (last * Sim3(last_kf_from_frame)).translation();
    std::vector<double> spacing;
    for (size_t i = 1; i < keyframes.size(); ++i)
      spacing.push_back((KfPose(keyframes[i]->id).translation() - KfPose(keyframes[i - 1]->id).translation()).norm());
    if (!spacing.empty()) {
      std::nth_element(spacing.begin(), spacing.begin() + static_cast<long>(spacing.size() / 2), spacing.end());
      reach = options.relocalization_max_jump_keyframes * spacing[spacing.size() / 2];
    }
    reach = std::max(reach, 2.0 * last_speed * std::max(0.0, frame->timestamp() - last_track_t));
    std::sort(cands.begin(), cands.end(), [&](const KeyframePtr& a, const KeyframePtr& b) {
      return (KfPose(a->id).translation() - last.translation()).norm() <
             (KfPose(b->id).translation() - last.translation()).norm();
    });
  }
  double median_residual = NAN;
  if (!tracked_residuals.empty()) {
    std::vector<float> r = tracked_residuals;
    std::nth_element(r.begin(), r.begin() + static_cast<long>(r.size() / 2), r.end());
    median_residual = r[r.size() / 2];
  }
  const int n = std::min<int>(static_cast<int>(cands.size()), options.relocalization_candidates_per_frame);
  for (int i = 0; i < n; ++i) {
    const KeyframePtr& c = cands[i];
    std::shared_ptr<const TrackingReference> ref;
    {
      std::lock_guard lock(current_mutex);
      ref = c->ref;
    }
    const TrackingResult res = TrackSE3(
        *ref, *frame, SE3(), options, AlignmentLevels{options.tracking_coarsest_level, options.tracking_finest_level});
    if (res.diverged || !res.good || res.good_per_good_bad < options.relocalization_th) continue;
    if (realtime() &&
        (res.mean_residual > options.health_max_residual || res.good_per_good_bad < options.health_min_inlier_share))
      continue;  // the same quality bar as tracking in real time
    const SE3 kf_from_frame = res.target_from_ref.Rigid().Inverse();
    if (reach > 0) {
      const double jump = ((KfPoseLocked(c->id) * Sim3(kf_from_frame)).translation() - last_position).norm();
      // Farther than the camera can have moved (a kidnap, or a false match): only with a
      // residual as good as the run's tracked frames.
      if (jump > reach && !(res.mean_residual <= options.relocalization_far_residual_factor * median_residual)) {
        spdlog::info(
            "lsdslam: relocalisation of frame {} on keyframe {} rejected: {:.3f} from the last pose "
            "(reach {:.3f}), residual {:.2f} vs the run's median {:.2f}",
            frame->id(), c->id, jump, reach, res.mean_residual, median_residual);
        continue;
      }
    }
    last_step_dt = 0;  // no velocity across a loss
    last_track_t = frame->timestamp();
    spdlog::info("lsdslam: relocalized frame {} on keyframe {}", frame->id(), c->id);
    lost = false;
    lost_flag = false;
    last_kf = c->id;
    last_kf_from_frame = kf_from_frame;
    const FrameHealth health = Record(frame, c->id, kf_from_frame, false, res, ref.get(), true);
    AddTiming(&t_track, MsSince(t0), [](TimingStats& s) {
      ++s.tracked_frames;
      ++s.relocalizations;
    });
    MappingJob job;
    job.mf = MappingFrame{frame, res.target_from_ref.Rigid(), res.bad_level1, res.mean_residual, res.hessian};
    job.kf_id = c->id;
    job.reactivate_kf = c->id;
    MarkDegraded(health, *c, &job);
    kf_requested = true;
    requested_at_kf = -2;
    Submit(std::move(job));
    return;
  }
  TrackingResult none;
  Record(frame, last_kf, last_kf_from_frame, true, none);
  AddTiming(&t_track, MsSince(t0), [](TimingStats& s) { ++s.frames_lost; });
}

}  // namespace serdp::lsdslam
