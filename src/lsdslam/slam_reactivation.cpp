// SlamSystem keyframe re-activation search: an existing keyframe near the frame that
// tracks well replaces a new keyframe, with a loop edge in the pose graph.
#include "slam_system_impl.h"

namespace serdp::lsdslam {

// Keyframe re-activation: an existing keyframe close to the frame that tracks well.
int SlamSystem::Impl::FindReactivation(const MappingJob& job, Sim3* world_from_frame_out, TrackingResult* best_res) {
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

void SlamSystem::Impl::Reactivate(int id) {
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

// Loop edge from a re-activation: the frame was tracked on both the current keyframe y and
// the re-activated keyframe x. The scale ratio is taken from the graph (weakly weighted).
void SlamSystem::Impl::AddReactivationEdge(int y, int x, const MappingFrame& mf, const TrackingResult& on_x,
                                           bool degraded) {
  std::lock_guard lock(graph_mutex);
  const double ratio = KfPose(x).scale() / KfPose(y).scale();
  const Sim3 A =
      Sim3(mf.frame_from_kf.Inverse()) * Sim3(Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero(), ratio);
  PoseGraphEdge e;
  e.from = y;
  e.to = x;
  e.from_from_to = A * Sim3(on_x.target_from_ref.Rigid());
  e.information = EdgeInformation(on_x.hessian, A, 1e2);
  if (degraded) {
    e.information *= options.health_degraded_edge_weight;
    e.degraded = true;
  }
  graph.AddEdge(e);
  std::lock_guard tl(timing_mutex);
  ++counts.constraints_added;
}

}  // namespace serdp::lsdslam
