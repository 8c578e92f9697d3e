// SlamSystem relocalisation after tracking loss: the frame is tracked on finalised
// keyframes nearest to the last known one.
#include "slam_system_impl.h"

namespace serdp::lsdslam {

void SlamSystem::Impl::TryRelocalize(const FramePtr& frame, Clock::time_point t0) {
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
    const TrackingResult res = TrackSE3(
        *ref, *frame, SE3(), options, AlignmentLevels{options.tracking_coarsest_level, options.tracking_finest_level});
    if (res.diverged || !res.good || res.good_per_good_bad < options.relocalization_th) continue;
    if (realtime() &&
        (res.mean_residual > options.health_max_residual || res.good_per_good_bad < options.health_min_inlier_share))
      continue;        // the same quality bar as tracking in real time
    last_step_dt = 0;  // no velocity across a loss
    spdlog::info("lsdslam: relocalized frame {} on keyframe {}", frame->id(), c->id);
    lost = false;
    lost_flag = false;
    const SE3 kf_from_frame = res.target_from_ref.Rigid().Inverse();
    last_kf = c->id;
    last_kf_from_frame = kf_from_frame;
    Record(frame, c->id, kf_from_frame, false, res, ref.get());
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

}  // namespace serdp::lsdslam
