// SlamSystem constraint search (reciprocal Sim(3) tests between keyframes) and pose-graph
// optimisation.
#include <map>

#include "slam_system_impl.h"

namespace serdp::lsdslam {

const char* ToString(ConstraintAttempt::Outcome o) {
  using O = ConstraintAttempt::Outcome;
  switch (o) {
    case O::kNotClose:
      return "not close";
    case O::kNotTested:
      return "not tested";
    case O::kConnected:
      return "connected";
    case O::kDiverged:
      return "diverged";
    case O::kFewInliers:
      return "few inliers";
    case O::kReciprocal:
      return "reciprocal";
    case O::kAccepted:
      return "accepted";
    case O::kMeasured:
      return "measured";
  }
  return "?";
}

// Reciprocal test between keyframes a (new) and b (Sim(3); SE(3) on the tracking levels for a
// window pair with constraint_window_se3). Adds an edge b -> a on success; *at gets the result.
bool SlamSystem::Impl::TestConstraint(const KeyframePtr& a, const KeyframePtr& b, bool parent_edge,
                                      ConstraintAttempt* at) {
  using O = ConstraintAttempt::Outcome;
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
  const bool se3 = at->window && options.constraint_window_se3;
  auto align = [&](const TrackingReference& r, const Frame& target, const DepthLevels& d, const Sim3& init) {
    if (se3)
      return TrackSE3(r, target, init.Rigid(), options,
                      AlignmentLevels{options.tracking_coarsest_level, options.tracking_finest_level});
    return TrackSim3(r, target, d, init, options,
                     AlignmentLevels{options.constraint_search_level_coarse, options.constraint_search_level_fine});
  };
  const TrackingResult ab = align(*ra, *b->frame, *db, b_from_a);  // b_from_a
  at->good_ab = ab.good_per_good_bad;
  at->from_from_to = ab.target_from_ref;
  at->information = ab.hessian;
  if (ab.diverged || ab.good_per_good_bad < 0.5f) {
    at->outcome = ab.diverged ? O::kDiverged : O::kFewInliers;
    spdlog::debug("lsdslam: constraint {}-{} rejected (a->b diverged {}, good {:.2f})", a->id, b->id, ab.diverged,
                  ab.good_per_good_bad);
    return false;
  }
  const TrackingResult ba = align(*rb, *a->frame, *da, b_from_a.Inverse());  // a_from_b
  at->good_ba = ba.good_per_good_bad;
  if (ba.diverged || ba.good_per_good_bad < 0.5f) {
    at->outcome = ba.diverged ? O::kDiverged : O::kFewInliers;
    spdlog::debug("lsdslam: constraint {}-{} rejected (b->a diverged {}, good {:.2f})", a->id, b->id, ba.diverged,
                  ba.good_per_good_bad);
    return false;
  }
  // Reciprocal consistency: b_from_a * a_from_b should be identity.
  const Vector7d e = (ab.target_from_ref * ba.target_from_ref).Log();
  const double maha = ReciprocalMahalanobis(ab, ba);
  at->reciprocal = maha;
  if (!(maha < 6000.0 * strict) && !(at->window && !options.constraint_window_reciprocal)) {
    at->outcome = O::kReciprocal;
    spdlog::debug("lsdslam: constraint {}-{} rejected (reciprocal {:.1f}; |v| {:.4f} |w| {:.4f} sigma {:.4f})", a->id,
                  b->id, maha, e.head<3>().norm(), e.segment<3>(3).norm(), e(6));
    return false;
  }
  PoseGraphEdge edge;
  edge.from = b->id;
  edge.to = a->id;
  edge.from_from_to = ab.target_from_ref;
  edge.information = ab.hessian;
  if (se3) edge.information(6, 6) += 1e6;  // an SE(3) alignment fixes the scale ratio at 1
  if (options.pose_graph_scale_fixed) edge.from_from_to.setScale(1.0);
  {
    std::lock_guard lock(graph_mutex);
    // A window edge is as sure as the chain it spans: downweighted where one of its odometry
    // edges is (the chain's weight is what it is compared with in the optimisation).
    if (at->window && options.constraint_window_health_weight) {
      for (int k = a->id; k != b->id && k >= 0; k = keyframes.at(static_cast<size_t>(k))->parent)
        for (const auto& g : graph.edges())
          if (g.odometry && g.to == k && g.degraded) edge.degraded = true;
      if (edge.degraded) edge.information *= options.health_degraded_edge_weight;
    }
    at->information = edge.information;
    if (at->window && !options.constraint_window_add) {
      at->outcome = O::kMeasured;
      return false;
    }
    graph.AddEdge(edge);
  }
  at->outcome = O::kAccepted;
  std::lock_guard lock(timing_mutex);
  ++counts.constraints_added;
  return true;
}

namespace {
constexpr int kLogNotCloseSpan = 8;  // GetConstraintAttempts: "not close" pairs up to this span
}  // namespace

void SlamSystem::Impl::FindConstraints(int id) {
  using O = ConstraintAttempt::Outcome;
  const auto t0 = Clock::now();
  KeyframePtr a = GetKf(id);
  float a_mean_idepth = 1.f;
  {
    std::lock_guard lock(current_mutex);
    if (a->ref) a_mean_idepth = a->ref->mean_idepth;
  }
  std::vector<ConstraintAttempt> log;
  std::vector<std::pair<KeyframePtr, size_t>> window;  // keyframe, its entry in `log`
  std::vector<std::pair<double, size_t>> cands;        // closeness, entry in `log`
  std::vector<KeyframePtr> kfs;
  {
    std::lock_guard lock(graph_mutex);
    kfs = keyframes;
    std::map<int, int> span;  // keyframe id -> keyframes back along a's parent chain
    for (int k = a->parent, n = 1; k >= 0; k = keyframes.at(static_cast<size_t>(k))->parent, ++n) span[k] = n;
    const Sim3 wa = KfPose(id);
    const double fov = 2.0 * std::atan(0.5 * camera.width / camera.fx);
    for (const auto& b : keyframes) {
      if (b->id == id || !b->finalized) continue;
      ConstraintAttempt at;
      at.from = b->id;
      at.to = id;
      at.span = span.count(b->id) ? span[b->id] : 0;
      at.window = options.constraint_window > 0 && at.span >= options.constraint_window_first &&
                  at.span <= options.constraint_window;
      if (b->id == a->parent && !at.window) continue;  // tied by the odometry edge
      const Sim3 a_from_b = wa.Inverse() * KfPose(b->id);
      const double d = a_from_b.translation().norm() * a_mean_idepth;
      at.closeness = d * d * options.kf_dist_weight * options.kf_dist_weight;
      at.angle = a_from_b.quaternion().angularDistance(Eigen::Quaterniond::Identity());
      bool connected = false;
      for (const auto& e : graph.edges())
        if (!e.odometry && ((e.from == id && e.to == b->id) || (e.from == b->id && e.to == id))) connected = true;
      if (connected) {
        at.outcome = O::kConnected;
      } else if (at.window) {
        window.push_back({b, log.size()});
        // Measured only: the pair takes its usual course as well (a second entry).
        if (!options.constraint_window_add && b->id != a->parent) {
          log.push_back(at);
          at.window = false;
        }
      }
      const bool close = at.closeness < options.close_candidate_dist2 && at.angle < fov;
      if (!connected && !at.window && close) cands.push_back({d, log.size()});
      // The log stays O(keyframes): pairs failing the closeness test only near the chain.
      if (!connected && !at.window && !close && (at.span == 0 || at.span > kLogNotCloseSpan)) continue;
      log.push_back(at);
    }
  }
  // The window's pairs whatever the closeness test says, nearest first.
  std::sort(window.begin(), window.end(), [&](const auto& x, const auto& y) { return x.first->id > y.first->id; });
  for (const auto& [b, i] : window) TestConstraint(a, b, false, &log[i]);
  std::sort(cands.begin(), cands.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  for (size_t c = 0; c < cands.size(); ++c) {
    ConstraintAttempt& at = log[cands[c].second];
    if (static_cast<int>(c) >= options.max_loop_closure_candidates) {
      at.outcome = O::kNotTested;
      continue;
    }
    TestConstraint(a, kfs.at(static_cast<size_t>(at.from)), false, &at);
  }
  AddTiming(&t_constraint, MsSince(t0), [](TimingStats& c) { ++c.constraint_searches; });
  if (!options.log_constraint_attempts) return;
  std::lock_guard lock(timing_mutex);
  constraint_log.insert(constraint_log.end(), log.begin(), log.end());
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
