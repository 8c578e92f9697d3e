// SlamSystem mapping stage: depth-map updates, keyframe finalisation and keyframe switches.
#include "slam_system_impl.h"

namespace serdp::lsdslam {

std::shared_ptr<const TrackingReference> SlamSystem::Impl::MakeRef(Keyframe& kf, const DepthLevels& depth) {
  const float b = options.tracking_right_baseline;
  const Frame& f = *kf.frame;
  if (b > 0 && !kf.right && !f.right_image.empty())
    kf.right = std::make_shared<const Frame>(f.id(), f.timestamp(), camera, f.right_for_tracking());
  return MakeTrackingReference(f, depth, options.tracking_occluded_margin, b > 0 ? kf.right.get() : nullptr, b,
                               options.camera_pixel_noise2, options.tracking_occluded_both_sides);
}

void SlamSystem::Impl::PublishCurrent(const KeyframePtr& kf, bool reset_count) {
  auto ref = MakeRef(*kf, *kf->frame->depth());
  std::lock_guard lock(current_mutex);
  kf->ref = ref;
  kf->depth = kf->frame->depth();
  current = kf;
  current_ref = ref;
  current_mapped = reset_count ? 0 : current_mapped + 1;
}

void SlamSystem::Impl::FinalizeCurrent() {
  const auto t0 = Clock::now();
  depth_map->Finalize();
  KeyframePtr kf = GetKf(map_kf);
  auto depth = kf->frame->depth();
  auto ref = MakeRef(*kf, *depth);
  kf->right.reset();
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
    if (realtime()) {
      constraint_queue.Push(kf->id);
    } else {
      FindConstraints(kf->id);
      RunOptimization(options.opt_iterations_per_run, 3);
    }
  }
}

void SlamSystem::Impl::ProcessMappingJob(const MappingJob& job) {
  if (job.reactivate_kf >= 0) {
    if (job.reactivate_kf != map_kf) {
      FinalizeCurrent();
      Reactivate(job.reactivate_kf);
    }
    return;
  }
  if (job.kf_id != map_kf) {
    // Real time: tracked on a keyframe the mapping has left while the frame waited in the queue.
    // Mapped all the same (never skipped): its pose re-expressed relative to the current keyframe
    // through the graph (frame units = the old keyframe's; divide by the scale for the new one).
    Sim3 old_from_cur;
    {
      std::lock_guard lock(graph_mutex);
      old_from_cur = KfPose(job.kf_id).Inverse() * KfPose(map_kf);
    }
    const Sim3 f = Sim3(job.mf.frame_from_kf) * old_from_cur;
    MappingJob moved = job;
    moved.mf.frame_from_kf = SE3(f.quaternion(), f.translation() / f.scale());
    moved.mf.bad_level1.clear();  // flags of the old keyframe's pixels
    moved.kf_id = map_kf;
    {
      std::lock_guard lock(timing_mutex);
      ++counts.frames_remapped;
    }
    ProcessMappingJob(moved);
    return;
  }
  const double tj = job.mf.frame ? job.mf.frame->timestamp() : -1;
  if (options.test_mapping_delay_ms > 0 && tj >= options.test_mapping_delay_from_s &&
      tj <= options.test_mapping_delay_to_s)
    std::this_thread::sleep_for(std::chrono::milliseconds(options.test_mapping_delay_ms));
  if (job.mf.frame) PrepareForMapping(*job.mf.frame);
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

void SlamSystem::Impl::PrepareForMapping(Frame& f) {
  if (f.measurements || !f.measure) return;
  f.measurements = f.measure();
  f.measure = nullptr;
}

void SlamSystem::Impl::ProcessRealtimeBatch(std::vector<MappingJob>& jobs) {
  size_t begin = 0;
  int skipped = 0;
  while (begin < jobs.size()) {
    // A relocalisation switch ends a run of jobs; every switch is honoured, in order.
    size_t end = begin;
    while (end < jobs.size() && jobs[end].reactivate_kf < 0) ++end;
    if (end > begin) {
      size_t pick = end - 1;  // the newest frame
      for (size_t i = begin; i < end; ++i)
        if (jobs[i].make_keyframe) {
          // The newest frame tracked on the requesting keyframe makes the new keyframe.
          pick = i;
          for (size_t k = i + 1; k < end; ++k)
            if (jobs[k].kf_id == jobs[i].kf_id) pick = k;
          jobs[pick].make_keyframe = true;
          break;
        }
      skipped += static_cast<int>(end - begin) - 1;
      ProcessMappingJob(jobs[pick]);
    }
    if (end < jobs.size()) ProcessMappingJob(jobs[end++]);
    begin = end;
  }
  if (skipped > 0) {
    std::lock_guard lock(timing_mutex);
    counts.frames_not_mapped += skipped;
  }
}

void SlamSystem::Impl::SwitchKeyframe(const MappingJob& job) {
  FinalizeCurrent();
  const auto t0 = Clock::now();
  if (options.do_kf_reactivation) {
    Sim3 wf;
    TrackingResult rr;
    const int r = FindReactivation(job, &wf, &rr);
    if (r >= 0) {
      AddReactivationEdge(map_kf, r, job.mf, rr, job.degraded);
      Reactivate(r);
      return;
    }
  }
  const int parent = map_kf;
  auto new_map = std::make_unique<DepthMap>(camera, options);
  const float factor = new_map->PropagateFrom(*depth_map, job.mf.frame, job.mf.frame_from_kf, job.mf.bad_level1);
  // Health: does the depth carried over by the tracked motion agree with the fresh measurement?
  float depth_ratio = NAN;
  int depth_ratio_points = 0;
  float depth_check_share = NAN;
  if (job.mf.frame->measurements) {
    const DepthMeasurementImage& m = *job.mf.frame->measurements;
    const auto& hyp = new_map->hypotheses();
    std::vector<float> r;
    const bool same_grid = hyp.size() == static_cast<size_t>(m.idepth.width) * static_cast<size_t>(m.idepth.height);
    if (same_grid)
      for (int y = 0; y < m.idepth.height; ++y)
        for (int x = 0; x < m.idepth.width; ++x) {
          const DepthHypothesis& h = hyp[static_cast<size_t>(y) * static_cast<size_t>(m.idepth.width) + x];
          const float rho = m.idepth(x, y);
          if (h.valid && h.idepth > 0 && rho > 0 && m.var(x, y) > 0 && std::isfinite(rho)) r.push_back(h.idepth / rho);
        }
    size_t carried = 0;
    for (const auto& hh : hyp) carried += hh.valid && hh.idepth > 0;
    if (same_grid && carried > 0) depth_check_share = static_cast<float>(r.size()) / static_cast<float>(carried);
    if (r.size() >= 50) {
      std::nth_element(r.begin(), r.begin() + static_cast<long>(r.size() / 2), r.end());
      depth_ratio = r[r.size() / 2];
      depth_ratio_points = static_cast<int>(r.size());
    }
  }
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
  kf->depth_ratio = depth_ratio;
  kf->depth_ratio_points = depth_ratio_points;
  kf->depth_check_share = depth_check_share;
  kf->from_degraded_frame = job.first_pass_degraded;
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
    // Degraded tracking measured this edge: let a loop closure correct it rather than the
    // confident chain before it.
    if (job.degraded || DepthRatioBad(depth_ratio, options) || DepthCheckWeak(depth_check_share, options)) {
      e.information *= options.health_degraded_edge_weight;
      e.degraded = true;
    }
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
Matrix7d SlamSystem::Impl::EdgeInformation(const Matrix7d& H, const Sim3& A, double scale_info) {
  Matrix7d h = H;
  h.row(6).setZero();
  h.col(6).setZero();
  const Matrix7d ad_inv = A.Inverse().Adjoint();
  Matrix7d info = ad_inv.transpose() * h * ad_inv;
  info(6, 6) += scale_info;
  return 0.5 * (info + info.transpose());
}

}  // namespace serdp::lsdslam
