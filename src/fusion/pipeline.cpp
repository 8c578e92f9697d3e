#include "fusion/pipeline.h"

#include <opencv2/core.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <tuple>
#include <variant>

#include "core/camera.h"
#include "core/error.h"
#include "core/ply.h"
#include "core/sonar_geometry.h"
#include "core/yaml.h"
#include "fusion/oculus_adapter.h"
#include "input/input.h"
#include "input/stereo_source.h"
#include "lsdslam/health.h"
#include "lsdslam/stereo/depth.h"
#include "lsdslam/stereo/disparity.h"
#include "lsdslam/stereo/rectifier.h"
#include "lsdslam/stereo/stereo_slam.h"
#include "oculus/ping.h"

namespace serdp::fusion {

namespace fs = std::filesystem;

void PipelineOptions::Validate() const {
  grid.Validate();
  acoustic.Validate();
  visual.Validate();
  SERDP_CHECK_ARG(max_frames >= 0, "max_frames must be >= 0");
  SERDP_CHECK_ARG(depth_every >= 1, "depth_every must be >= 1");
  SERDP_CHECK_ARG(clear_density > 0 && clear_density <= 1, "clear_density must be in (0, 1]");
  SERDP_CHECK_ARG(bounds_margin >= 0 && max_volume_m3 > 0 && max_pose_gap >= 0, "bounds/pose limits must be >= 0");
  SERDP_CHECK_ARG(!bounds || !bounds->isEmpty(), "bounds are empty");
  SERDP_CHECK_ARG(!bounds || (bounds->min().allFinite() && bounds->max().allFinite()), "bounds must be finite numbers");
  SERDP_CHECK_ARG(std::isfinite(grid.voxel_size) && grid.voxel_size > 0, "voxel size must be a positive number");
  SERDP_CHECK_ARG(std::isfinite(max_memory_mb) && max_memory_mb > 0, "max_memory_mb must be a positive number");
}

void PipelineOptions::Describe(YamlWriter& y) const {
  y.Field("poses", poses);
  y.Field("extrinsic", extrinsic);
  y.Field("calibration", calibration);
  y.Field("scene", scene);
  y.Section("grid", grid);
  y.Section("acoustic", acoustic);
  y.Section("visual", visual);
  y.Field("vision", vision);
  y.Field("sonar", sonar);
  y.Field("max_frames", max_frames);
  y.Field("depth_every", depth_every);
  y.Field("slam_keyframe_depth", slam_keyframe_depth);
  y.Field("depth_times", depth_times);
  y.Field("clear_density", clear_density);
  if (bounds)
    y.Field("bounds", std::vector<double>{bounds->min().x(), bounds->min().y(), bounds->min().z(), bounds->max().x(),
                                          bounds->max().y(), bounds->max().z()});
  else
    y.Null("bounds");
  y.Field("bounds_margin", bounds_margin);
  y.Field("max_volume_m3", max_volume_m3);
  y.Field("max_pose_gap", max_pose_gap);
  y.Field("max_memory_mb", max_memory_mb);
  y.Field("log_sonar_shadow", log_sonar_shadow);
}

std::vector<Eigen::Vector3d> ReadPlyVertices(const fs::path& path) {
  const PlyVertices v = ReadPlyVertexTable(path);
  const int cx = v.Column("x"), cy = v.Column("y"), cz = v.Column("z");
  if (cx < 0 || cy < 0 || cz < 0) throw FormatError(path.string() + ": vertices have no x y z");
  std::vector<Eigen::Vector3d> pts(v.size());
  for (size_t i = 0; i < pts.size(); ++i) pts[i] = {v.At(i, cx), v.At(i, cy), v.At(i, cz)};
  return pts;
}

namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct Inputs {
  std::string kind;  // an input kind with pings: "sim", "mov", "mcap", "bag"
  fs::path path;     // the folder or the file
  input::RosTopics topics;
  SonarExtrinsic extrinsic;
  int64_t wall_epoch_ns = 0;
  fs::path calibration, groundtruth, scene_ply;
};

input::InputOptions PingsOnly(const input::RosTopics& topics) {
  input::InputOptions o;
  o.frames = false;
  o.topics = topics;
  return o;
}

// The camera-to-sonar extrinsic: the file given, else the one beside the input or what it
// carries; nullopt when there is none.
std::optional<SonarExtrinsic> FindExtrinsic(const input::Input& probe, const std::optional<fs::path>& file) {
  if (file) return ReadSonarExtrinsic(*file);
  return probe.Extrinsic();
}

std::string NoExtrinsic(const input::Input& probe) {
  const std::string carried = probe.kind() == "mcap" || probe.kind() == "bag" ? " and no tf_static to the sonar" : "";
  return "no camera-to-sonar extrinsic: " + probe.files().extrinsic.string() + carried;
}

Inputs Resolve(const fs::path& path, const PipelineOptions& o) {
  Inputs in;
  in.path = path;
  in.topics = o.topics;
  {
    // The input layer knows the layouts, where their side files live and what they embed.
    const auto probe = input::Open(path, PingsOnly(o.topics));
    in.kind = probe->kind();
    if (!probe->has_pings())
      throw IoError("no sonar pings in " + path.string() +
                    " (a serdp_sim data set with sonar/pings.csv, a .mov with a sonar track, an .mcap / .bag with a "
                    "sonar topic)");
    in.calibration = probe->files().calibration;
    in.wall_epoch_ns = probe->WallEpochNs().value_or(0);
    in.groundtruth = probe->files().groundtruth;
    if (in.kind == "sim") in.scene_ply = probe->files().root / "scene.ply";
    if (auto e = FindExtrinsic(*probe, o.extrinsic))
      in.extrinsic = *e;
    else
      throw IoError(NoExtrinsic(*probe) + " (give --extrinsic)");
  }
  if (o.calibration) in.calibration = *o.calibration;
  if (o.scene) {
    in.scene_ply = *o.scene;
    if (!fs::exists(in.scene_ply)) throw IoError("scene not found: " + in.scene_ply.string());
  }
  if (o.calibration && !fs::exists(in.calibration)) throw IoError("calibration not found: " + in.calibration.string());
  return in;
}

std::unique_ptr<input::StereoSource> OpenStereo(const Inputs& in) {
  return input::OpenStereoSource(in.path, in.topics);
}

StereoCalibration Calibration(const Inputs& in, const input::StereoSource& src) {
  if (fs::exists(in.calibration)) return ReadStereoCalibration(in.calibration);
  if (auto c = src.Calibration()) return *c;
  throw IoError("no stereo calibration: " + in.calibration.string() + " missing and the input carries none");
}

// Calls fn(t_seconds, ping) for every ping of the input, in time order.
void Progress(const PipelineOptions& o, const char* stage, int64_t done, int64_t total) {
  if (o.progress) o.progress(stage, done, total);
}

// True (and the stage recorded) once a stop was requested.
bool Stopped(const PipelineOptions& o, PipelineStats* stats, const char* stage) {
  if (!o.stop.stop_requested()) return false;
  if (!stats->interrupted) spdlog::warn("stopped during the {} stage: keeping what was fused so far", stage);
  stats->interrupted = true;
  stats->interrupted_in = stage;
  return true;
}

// Calls fn(t_seconds, ping) for every parsable ping of the input, in time order, until stop()
// or fn returns false; counts the pings read and the unparsable ones (warned).
void ForEachPingOf(const fs::path& path, const input::RosTopics& topics, const std::function<bool()>& stop,
                   int64_t* pings_read, int64_t* unparsable,
                   const std::function<bool(double, const oculus::PingView&)>& fn) {
  const auto pings = input::Open(path, PingsOnly(topics));
  while (auto s = pings->Next()) {
    if (stop()) break;
    const auto* p = std::get_if<input::Ping>(&*s);
    if (!p) continue;
    ++*pings_read;
    std::string err;
    const auto view = p->View(&err);
    if (!view) {
      ++*unparsable;
      spdlog::warn("{}: ping {} not parsable: {}", path.string(), p->index, err);
      continue;
    }
    if (!fn(static_cast<double>(p->t.ns) * 1e-9, *view)) break;
  }
  *unparsable += pings->corrupt_pings();
}

void ForEachPing(const Inputs& in, const PipelineOptions& o, const char* stage, PipelineStats* stats,
                 const std::function<void(double, const oculus::PingView&)>& fn) {
  ForEachPingOf(
      in.path, in.topics, [&] { return Stopped(o, stats, stage); }, &stats->pings, &stats->pings_unparsable,
      [&](double t, const oculus::PingView& ping) {
        fn(t, ping);
        return true;
      });
}

Eigen::Isometry3d LeftFromSonar(const SonarExtrinsic& e) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = e.R.transpose();
  T.translation() = -e.R.transpose() * e.t;
  return T;
}

// The SLAM world (first left camera) re-expressed in the ground truth's world by the ground
// truth pose at the first SLAM pose: a gauge choice for evaluation, no drift correction.
void AnchorToGroundTruth(const Trajectory& gt, Trajectory* traj, PipelineStats* stats) {
  if (traj->empty()) return;
  const auto g0 = InterpolatePose(gt, traj->front().t, 0.05);
  if (!g0) return;
  const Eigen::Isometry3d A = *g0 * traj->front().Pose().inverse();
  double se = 0;
  int n = 0;
  for (auto& p : *traj) {
    p = StampedPose::From(p.t, A * p.Pose());
    if (const auto g = InterpolatePose(gt, p.t, 0.05)) {
      se += (g->translation() - p.p).squaredNorm();
      ++n;
    }
  }
  stats->aligned_to_groundtruth = true;
  if (n) stats->slam_ate_m = std::sqrt(se / n);
}

// One ping into the scale check, at the SLAM pose interpolated at its time (none: skipped).
void AddScaleCheckPing(SonarScaleCheck& check, const Trajectory& slam_poses, const Eigen::Isometry3d& left_from_sonar,
                       double t, const oculus::SonarImage& img, const AcousticOptions& acoustic, double max_pose_gap) {
  if (const auto slam_pose = InterpolatePose(slam_poses, t, max_pose_gap))
    check.AddPing(*slam_pose * left_from_sonar, img, DetectReturns(img, acoustic));
}

void LogScaleCheck(const ScaleCheck& c) {
  spdlog::info("scale check: sonar / map range {:.4f} (quartiles {:.4f} {:.4f}) over {} beam groups in {} pings",
               c.ratio_median, c.ratio_q25, c.ratio_q75, c.groups, c.pings);
}

}  // namespace

PipelineResult RunPipeline(const fs::path& input, const PipelineOptions& options) {
  options.Validate();
  const Inputs in = Resolve(input, options);
  PipelineResult res{VoxelGrid(options.grid), {}, {}, {}, {}, {}, {}, {}};
  PipelineStats& st = res.stats;
  st.input_kind = in.kind;
  res.wall_epoch_ns = in.wall_epoch_ns;
  if (fs::exists(in.groundtruth)) res.groundtruth = ReadTumTrajectory(in.groundtruth);
  if (!in.scene_ply.empty() && fs::exists(in.scene_ply)) res.true_surface = ReadPlyVertices(in.scene_ply);
  const Eigen::Isometry3d left_from_sonar = LeftFromSonar(in.extrinsic);

  // Poses: a trajectory file, or the stereo SLAM on the input's frames.
  std::vector<double> depth_times;  // frames whose stereo depth enters the visual update
  std::vector<lsdslam::stereo::StereoSlam::KeyframeDepth> keyframe_maps;
  std::vector<Eigen::Vector3f> slam_map;  // the SLAM's cloud in its own world, for the scale check
  Trajectory slam_traj;                   // the SLAM's poses in that world (before any anchoring)
  std::vector<std::tuple<double, double, double>> tracking_weight;  // [t0, t1]: weight of the depth
  const bool need_stereo = !options.poses || options.vision;
  std::unique_ptr<input::StereoSource> src;
  std::optional<StereoCalibration> calib;
  if (need_stereo) {
    src = OpenStereo(in);
    calib = Calibration(in, *src);
  }
  auto t0 = std::chrono::steady_clock::now();
  if (options.poses) {
    res.trajectory = ReadTumTrajectory(*options.poses);
    st.pose_source = "file";
  } else {
    lsdslam::stereo::StereoSlamOptions so;
    so.slam.threaded = false;  // deterministic, and no frame dropped
    // The keyframe maps are the vision input here: the tracking blur stays out of the mapping,
    // which keeps them dense (demo vision IoU 0.708 -> 0.725, fused 0.700 -> 0.723; the stereo
    // default keeps it in the maps for the flat-shaded cad scene, docs/lsdslam.md "Fifth pass").
    so.tracking_blur_maps = false;
    lsdslam::stereo::StereoSlam slam(*calib, so);
    while (auto f = src->Next()) {
      if (options.max_frames > 0 && st.frames >= options.max_frames) break;
      if (Stopped(options, &st, "slam")) break;
      slam.ProcessFrame(f->timestamp, f->left, f->right);
      ++st.frames;
      Progress(options, "slam", st.frames, src->size());
    }
    slam.Finish();
    res.trajectory = slam.GetTrajectory();
    if (options.sonar) {
      slam_traj = res.trajectory;
      for (const auto& p : slam.GetPointCloud()) slam_map.emplace_back(p.x, p.y, p.z);
    }
    // Tracking health per frame time: lost frames give no depth, degraded ones half weight.
    for (const auto& h : slam.GetFrameHealth())
      if (h.lost) tracking_weight.emplace_back(h.timestamp, h.timestamp, 0.0);
    for (const auto& seg : slam.GetHealth().segments)
      if (seg.verdict != lsdslam::HealthVerdict::kOk)
        tracking_weight.emplace_back(seg.t0, seg.t1, seg.verdict == lsdslam::HealthVerdict::kLost ? 0.0 : 0.5);
    const Trajectory kfs = slam.GetKeyframeTrajectory();
    if (options.slam_keyframe_depth) keyframe_maps = slam.GetKeyframeDepthMaps();
    st.keyframes = static_cast<int64_t>(kfs.size());
    for (const auto& k : kfs) depth_times.push_back(k.t);
    st.pose_source = "stereo_slam";
    st.seconds_slam = Seconds(t0);
    spdlog::info("stereo SLAM: {} frames, {} poses, {} keyframes ({:.1f} s)", st.frames, res.trajectory.size(),
                 st.keyframes, st.seconds_slam);
    if (res.groundtruth) AnchorToGroundTruth(*res.groundtruth, &res.trajectory, &st);
  }
  if (st.interrupted) return res;
  if (res.trajectory.size() < 2) throw FormatError("fewer than 2 camera poses: nothing to fuse");
  std::sort(res.trajectory.begin(), res.trajectory.end(),
            [](const StampedPose& a, const StampedPose& b) { return a.t < b.t; });

  // Working volume: the robust box of the strongest returns, clipped to the sonar's reach along
  // the poses (one pass of detection only).
  if (options.bounds) {
    st.bounds = *options.bounds;
    st.bounds_source = "given";
  } else {
    std::vector<double> xs[3], ranges;
    std::vector<Eigen::Isometry3d> sonar_poses;
    double half_bearing = 0, half_elevation = 0;
    ForEachPing(in, options, "bounds", &st, [&](double t, const oculus::PingView& ping) {
      const auto pose = InterpolatePose(res.trajectory, t, options.max_pose_gap);
      if (!pose) return;
      const oculus::SonarImage img = ToPolarImage(ping);
      const BeamDetections det = DetectReturns(img, options.acoustic);
      const Eigen::Isometry3d ws = *pose * left_from_sonar;
      sonar_poses.push_back(ws);
      half_bearing = std::max({half_bearing, std::abs(img.bearings.front()), std::abs(img.bearings.back())});
      half_elevation = std::max(half_elevation, 0.5 * img.elevation_aperture);
      // The strongest return of each beam (the scene, not near-field clutter), at elevation 0.
      for (const auto& ret : StrongestReturns(img, det, options.acoustic, 4)) {
        ranges.push_back(ret.range);
        const Eigen::Vector3d p = ws * SonarPolarToCartesian({ret.range, img.bearings[ret.beam], 0});
        for (int k = 0; k < 3; ++k) xs[k].push_back(p[k]);
      }
    });
    st.pings = st.pings_unparsable = 0;
    if (st.interrupted) return res;
    if (xs[0].size() < 10) throw FormatError("the pings show (almost) no returns: cannot bound the working volume");
    Eigen::AlignedBox3d returns;
    for (int k = 0; k < 3; ++k) {
      auto& v = xs[k];
      std::sort(v.begin(), v.end());
      returns.min()[k] = v[v.size() * 2 / 100] - options.bounds_margin;
      returns.max()[k] = v[v.size() * 98 / 100] + options.bounds_margin;
    }
    // The sonar's reach: every fan (out to the 98th percentile of the strongest returns' range,
    // plus the margin) along the poses. Returns the sonar saw off its beam axis (elevation) or
    // clutter far out do not stretch the box beyond what any ping covered.
    std::sort(ranges.begin(), ranges.end());
    st.bounds_reach_m = ranges[ranges.size() * 98 / 100] + options.bounds_margin;
    Eigen::AlignedBox3d reach;
    for (const auto& ws : sonar_poses) {
      reach.extend(ws.translation());
      for (double b : {-half_bearing, 0.0, half_bearing})
        for (double e : {-half_elevation, 0.0, half_elevation})
          reach.extend(ws * SonarPolarToCartesian({st.bounds_reach_m, b, e}));
    }
    st.bounds = returns.intersection(reach);
    st.bounds_source = "auto";
    if (st.bounds.isEmpty()) throw FormatError("the pings' returns lie outside the sonar's reach: give the bounds");
    if (st.bounds.volume() > options.max_volume_m3)
      throw InvalidArgument("automatic working volume of " + std::to_string(st.bounds.volume()) +
                            " m^3 exceeds max_volume_m3 (give the bounds)");
  }
  {
    // Every block of the working volume may be allocated: refuse before fusing, not at 6.8 GB.
    const Eigen::Vector3d blocks =
        (st.bounds.sizes() / (VoxelGrid::kBlockSide * options.grid.voxel_size)).array().ceil() + 1;
    const double need = blocks.prod() * static_cast<double>(VoxelGrid::BytesPerBlock());
    if (need > options.max_memory_mb * 1e6) {
      char msg[320];
      std::snprintf(msg, sizeof msg,
                    "a %.3g m^3 working volume at %.3g m voxels may need %.1f GB, above the memory limit of %.0f MB "
                    "(serdp_fuse --max-memory-mb): use a coarser --voxel or smaller --bounds",
                    st.bounds.volume(), options.grid.voxel_size, need / 1e9, options.max_memory_mb);
      throw InvalidArgument(msg);
    }
  }
  spdlog::info("working volume ({}) [{:.2f} {:.2f} {:.2f}] .. [{:.2f} {:.2f} {:.2f}] m, {:.2f} m^3", st.bounds_source,
               st.bounds.min().x(), st.bounds.min().y(), st.bounds.min().z(), st.bounds.max().x(), st.bounds.max().y(),
               st.bounds.max().z(), st.bounds.volume());

  // Visual update: the stereo depth (with variance) of the keyframes, or every n-th frame.
  if (options.vision) {
    t0 = std::chrono::steady_clock::now();
    src = OpenStereo(in);
    lsdslam::stereo::StereoRectifier rectifier(*calib);
    const auto& g = rectifier.Geometry();
    lsdslam::stereo::StereoDepthModel model;
    model.focal_px = g.f;
    model.baseline_m = g.baseline;
    lsdslam::stereo::MatcherOptions mo;
    // Every depth from the SLAM's default closest depth on: a fixed pixel range cuts close
    // objects off at high resolution or wide baselines.
    mo.max_disparity = lsdslam::stereo::MaxDisparityForDepth(g.f, g.baseline,
                                                             lsdslam::stereo::StereoSlamOptions{}.min_depth_m, g.width);
    VisualIntegrator visual(res.grid, options.visual, st.bounds);
    int64_t index = 0;
    size_t next_kf = 0;
    if (!options.depth_times.empty()) depth_times = options.depth_times;
    const bool explicit_times = !depth_times.empty() || !options.poses;
    std::sort(depth_times.begin(), depth_times.end());
    while (auto f = src->Next()) {
      if (options.max_frames > 0 && index >= options.max_frames) break;
      if (Stopped(options, &st, "vision")) break;
      bool use = false;
      if (!explicit_times) {
        use = index % options.depth_every == 0;
      } else {
        while (next_kf < depth_times.size() && depth_times[next_kf] < f->timestamp - 1e-6) ++next_kf;
        use = next_kf < depth_times.size() && std::abs(depth_times[next_kf] - f->timestamp) < 1e-6;
      }
      ++index;
      Progress(options, "vision", index, src->size());
      if (!use) continue;
      const auto pose = InterpolatePose(res.trajectory, f->timestamp, 0.0);
      if (!pose) {
        ++st.depth_maps_skipped;
        continue;
      }
      cv::Mat lr, rr;
      rectifier.Rectify(f->left, f->right, &lr, &rr);
      const auto disp = lsdslam::stereo::ComputeSerdpDisparity(lr, rr, mo);
      DepthObservation obs;
      obs.width = g.width;
      obs.height = g.height;
      obs.fx = obs.fy = g.f;
      obs.cx = g.cx;
      obs.cy = g.cy;
      Eigen::Isometry3d left_from_rect = Eigen::Isometry3d::Identity();
      left_from_rect.linear() = g.R_left.transpose();
      obs.world_from_camera = *pose * left_from_rect;
      const auto kf = std::find_if(keyframe_maps.begin(), keyframe_maps.end(),
                                   [&](const auto& k) { return std::abs(k.timestamp - f->timestamp) < 1e-6; });
      if (kf != keyframe_maps.end()) {
        // The SLAM's keyframe map (same rectified camera); var <= 0 marks pixels without depth.
        const lsdslam::ImageF &id = kf->depth->idepth[0], &var = kf->depth->var[0];
        obs.width = kf->camera.width;
        obs.height = kf->camera.height;
        obs.fx = kf->camera.fx;
        obs.fy = kf->camera.fy;
        obs.cx = kf->camera.cx;
        obs.cy = kf->camera.cy;
        obs.inverse_depth = id.data;
        obs.inverse_depth_variance = var.data;
        for (size_t i = 0; i < obs.inverse_depth.size(); ++i)
          if (!(obs.inverse_depth_variance[i] > 0)) obs.inverse_depth[i] = 0.f;
      } else {
        const auto inv = lsdslam::stereo::DisparityToInverseDepth(disp, model);
        cv::Mat id = inv.idepth.isContinuous() ? inv.idepth : inv.idepth.clone();
        cv::Mat var = inv.variance.isContinuous() ? inv.variance : inv.variance.clone();
        obs.inverse_depth.assign(id.ptr<float>(), id.ptr<float>() + id.total());
        obs.inverse_depth_variance.assign(var.ptr<float>(), var.ptr<float>() + var.total());
      }
      // The turbidity signal is the stereo density of the pair, whichever depth enters, times
      // the SLAM's tracking health at that frame.
      double tracking = 1.0;
      for (const auto& [a, b, w] : tracking_weight)
        if (f->timestamp >= a - 1e-6 && f->timestamp <= b + 1e-6) tracking = std::min(tracking, w);
      obs.quality = static_cast<float>(tracking * std::min(1.0, disp.Density() / options.clear_density));
      res.depth_times.push_back(f->timestamp);
      const auto vs = visual.Integrate(obs);
      ++(vs.skipped ? st.depth_maps_skipped : st.depth_maps_fused);
      if (!vs.skipped && kf != keyframe_maps.end()) ++st.depth_maps_from_slam;
    }
    const ThinSurfaceStats thin = visual.Finish();
    if (thin.hits)
      spdlog::info("thin surface: {} of {} camera hit voxels off the averaged surface", thin.demoted, thin.hits);
    if (!options.poses)
      st.frames = std::max(st.frames, index);
    else
      st.frames = index;
    st.seconds_vision = Seconds(t0);
    spdlog::info("vision: {} depth maps fused, {} skipped in {:.1f} s", st.depth_maps_fused, st.depth_maps_skipped,
                 st.seconds_vision);
  }
  // Acoustic update, ping by ping, after the visual one: the cameras' surfaces cast the acoustic
  // shadows (AcousticOptions::shadow_from_vision).
  t0 = std::chrono::steady_clock::now();
  AcousticIntegrator acoustic(res.grid, options.acoustic, st.bounds);
  std::optional<SonarScaleCheck> scale_check;
  if (!slam_map.empty()) scale_check.emplace(slam_map);
  // One pass over the pings. Only the last one feeds the scale check and reports progress.
  auto sonar_pass = [&](PipelineStats& s, bool last) {
    ForEachPing(in, options, "sonar", &s, [&](double t, const oculus::PingView& ping) {
      const auto pose = InterpolatePose(res.trajectory, t, options.max_pose_gap);
      if (!pose) {
        ++s.pings_without_pose;
        return;
      }
      const oculus::SonarImage img = ToPolarImage(ping);
      acoustic.Integrate(img, *pose * left_from_sonar);
      ++s.pings_fused;
      if (!last) return;
      if (scale_check)
        AddScaleCheckPing(*scale_check, slam_traj, left_from_sonar, t, img, options.acoustic, options.max_pose_gap);
      Progress(options, "sonar", s.pings, -1);
    });
  };
  // Elevation from consistency (AcousticOptions::support_passes): pass 1 (its counts discarded),
  // its sonar log-odds kept as the support, then the sonar model cleared and every ping
  // integrated again.
  std::optional<SonarSupport> support;
  if (options.sonar && !st.interrupted && options.acoustic.support_passes > 0) {
    PipelineStats scratch = st;
    sonar_pass(scratch, false);
    st.interrupted = scratch.interrupted;
    st.interrupted_in = scratch.interrupted_in;
    support.emplace(res.grid);
    res.grid.ClearSonar();
    acoustic.SetSupport(&*support);
    spdlog::info("sonar: support pass done ({:.1f} s)", Seconds(t0));
  }
  if (options.log_sonar_shadow) acoustic.SetShadowLog(&res.shadow_log.emplace());
  if (options.sonar && !st.interrupted) sonar_pass(st, true);
  if (scale_check) {
    st.scale_check = scale_check->Result();
    LogScaleCheck(*st.scale_check);
    if (!st.scale_check->Warning().empty()) spdlog::warn("{}", st.scale_check->Warning());
  }
  st.seconds_sonar = Seconds(t0);
  spdlog::info("sonar: {} of {} pings fused ({} without a pose, {} unparsable) in {:.1f} s", st.pings_fused, st.pings,
               st.pings_without_pose, st.pings_unparsable, st.seconds_sonar);

  return res;
}

SonarCheckResult CheckScaleAgainstSonar(const fs::path& input, const Trajectory& slam_poses,
                                        const std::vector<Eigen::Vector3f>& world_points,
                                        const SonarCheckOptions& options) {
  options.check.Validate();
  options.acoustic.Validate();
  SERDP_CHECK_ARG(std::isfinite(options.max_pose_gap) && options.max_pose_gap >= 0, "max_pose_gap must be >= 0");
  if (options.extrinsic && !fs::exists(*options.extrinsic))
    throw IoError("sonar extrinsic not found: " + options.extrinsic->string());
  SonarCheckResult r;
  std::optional<SonarExtrinsic> extrinsic;
  {
    const auto probe = input::Open(input, PingsOnly(options.topics));
    if (!probe->has_pings()) return r;  // no sonar: nothing to check against
    extrinsic = FindExtrinsic(*probe, options.extrinsic);
    if (!extrinsic) r.skipped = NoExtrinsic(*probe);
  }
  if (extrinsic && (slam_poses.size() < 2 || world_points.empty()))
    r.skipped = "the SLAM gave " + std::to_string(slam_poses.size()) + " poses and " +
                std::to_string(world_points.size()) + " map points";
  if (!r.skipped.empty()) return r;
  const auto t0 = std::chrono::steady_clock::now();
  Trajectory poses = slam_poses;  // InterpolatePose wants them in time order
  std::sort(poses.begin(), poses.end(), [](const StampedPose& a, const StampedPose& b) { return a.t < b.t; });
  const Eigen::Isometry3d left_from_sonar = LeftFromSonar(*extrinsic);
  SonarScaleCheck check(world_points, options.check);
  const double t_end = poses.back().t + options.max_pose_gap;
  int64_t read = 0, unparsable = 0;
  ForEachPingOf(
      input, options.topics, [&] { return options.stop.stop_requested(); }, &read, &unparsable,
      [&](double t, const oculus::PingView& ping) {
        if (t > t_end) return false;  // time order: no later ping has a pose
        AddScaleCheckPing(check, poses, left_from_sonar, t, ToPolarImage(ping), options.acoustic, options.max_pose_gap);
        return true;
      });
  r.check = check.Result();
  LogScaleCheck(*r.check);
  spdlog::debug("scale check: {} pings read ({} unparsable) in {:.2f} s", read, unparsable, Seconds(t0));
  return r;
}

}  // namespace serdp::fusion
