// SlamSystem: public API, initialisation and keyframe notifications (slam_system.h).
#include "lsdslam/slam_system.h"

#include <map>
#include <sstream>

#include "slam_system_impl.h"

namespace serdp::lsdslam {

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
     << ", not mapped " << frames_not_mapped << ", dropped " << frames_dropped << ", remapped " << frames_remapped
     << "; waited: tracking " << tracking_wait_ms << " ms, mapping " << mapping_wait_ms << " ms";
  return os.str();
}

void SlamSystem::Impl::Initialize(const FramePtr& frame) {
  depth_map = std::make_unique<DepthMap>(camera, options);
  PrepareForMapping(*frame);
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
  kf->ref = MakeRef(*kf, *kf->depth);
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

void SlamSystem::Impl::NotifyKeyframe(KeyframeEvent::Kind kind, const KeyframePtr& kf) {
  if (!observer) return;
  KeyframeEvent ev;
  ev.kind = kind;
  ev.pose = KeyframePose{kf->id, kf->frame->id(), kf->frame->timestamp(), KfPoseLocked(kf->id)};
  const auto d = kf->frame->depth();
  ev.num_valid_points = d ? d->num_valid0 : 0;
  observer->OnKeyframe(ev);
}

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

std::vector<ConstraintAttempt> SlamSystem::GetConstraintAttempts() const {
  std::lock_guard lock(impl_->timing_mutex);
  return impl_->constraint_log;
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
  t.tracking_wait_ms = impl_->wait_tracking_ms;
  t.mapping_wait_ms = impl_->wait_mapping_ms;
  return t;
}

void SlamSystem::NoteSkippedFrames(int n) {
  if (n > 0 && impl_->initialized) impl_->dropped_since_tracked += n;
}

std::vector<FrameHealth> SlamSystem::GetFrameHealth() const {
  std::lock_guard lock(impl_->traj_mutex);
  std::vector<FrameHealth> out;
  out.reserve(impl_->records.size());
  for (const auto& r : impl_->records) out.push_back(r.health);
  return out;
}

std::vector<KeyframeHealth> SlamSystem::GetKeyframeHealth() const {
  std::lock_guard lock(impl_->graph_mutex);
  std::vector<KeyframeHealth> out;
  std::map<int, size_t> index;
  for (const auto& k : impl_->keyframes) {
    index[k->id] = out.size();
    KeyframeHealth h;
    h.keyframe_id = k->id;
    h.frame_id = k->frame->id();
    h.timestamp = k->frame->timestamp();
    h.depth_ratio = k->depth_ratio;
    h.depth_ratio_points = k->depth_ratio_points;
    h.depth_check_share = k->depth_check_share;
    h.parent = k->parent;
    out.push_back(std::move(h));
  }
  for (const auto& e : impl_->graph.edges()) {
    auto a = index.find(e.from), b = index.find(e.to);
    if (a == index.end() || b == index.end()) continue;
    out[a->second].linked.push_back(e.to);
    out[b->second].linked.push_back(e.from);
  }
  return out;
}

HealthReport SlamSystem::GetHealth() const {
  return AssessHealth(GetFrameHealth(), GetKeyframeHealth(), impl_->options);
}

const Options& SlamSystem::options() const { return impl_->options; }
bool SlamSystem::tracking_lost() const { return impl_->lost_flag; }
int SlamSystem::num_keyframes() const {
  std::lock_guard lock(impl_->graph_mutex);
  return static_cast<int>(impl_->keyframes.size());
}

}  // namespace serdp::lsdslam
