// SlamSystem constraint search (reciprocal Sim(3) tests between keyframes) and pose-graph
// optimisation.
#include "slam_system_impl.h"

namespace serdp::lsdslam {

// Reciprocal Sim(3) test between keyframes a (new) and b. Adds an edge b -> a on success.
bool SlamSystem::Impl::TestConstraint(const KeyframePtr& a, const KeyframePtr& b, bool parent_edge) {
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

void SlamSystem::Impl::FindConstraints(int id) {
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

void SlamSystem::Impl::RunOptimization(int iterations, int max_chunks) {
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

}  // namespace serdp::lsdslam
