#pragma once
// Shared helpers of the stereo SLAM tests.
#include <gtest/gtest.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <regex>
#include <sstream>

#include "core/camera.h"
#include "core/error.h"
#include "eval/metrics.h"
#include "eval/pose_track.h"
#include "input/stereo_source.h"
#include "lsdslam/stereo/stereo_slam.h"
#include "stereo_test_util.h"
#include "test_util.h"

namespace serdp::lsdslam::stereo::testing {

// The stereo SLAM reads its pairs through the input layer.
using input::OpenEurocSource;
using input::StereoSource;

namespace fs = std::filesystem;

inline fs::path EurocMav0() { return serdp::test::SharedDataDir() / "euroc-v101-micro" / "mav0"; }

struct RunResult {
  Trajectory traj, keyframes;
  std::vector<double> scales;
  PointCloud cloud;
  StereoTiming timing;
  HealthReport health;
  std::vector<FrameHealth> frame_health;
};

// As fast as the SLAM takes frames, in the mode `o` says (threaded offline by default); the
// first `max_frames` pairs (0 = all).
inline RunResult RunSlam(StereoSource& src, const StereoSlamOptions& o, int max_frames = 0) {
  const auto calib = src.Calibration();
  if (!calib) throw Error(src.Describe() + ": no calibration");
  StereoSlam slam(*calib, o);
  int n = 0;
  while (max_frames == 0 || n++ < max_frames) {
    auto f = src.Next();
    if (!f) break;
    slam.ProcessFrame(f->timestamp, f->left, f->right);
  }
  slam.Finish();
  return {
      slam.GetTrajectory(), slam.GetKeyframeTrajectory(), slam.GetKeyframeScales(), slam.GetPointCloud(), slam.timing(),
      slam.GetHealth(),     slam.GetFrameHealth()};
}

inline RunResult RunSequential(StereoSource& src, StereoSlamOptions o, int max_frames = 0) {
  o.slam.threaded = false;
  return RunSlam(src, o, max_frames);
}

// Largest position difference between two trajectories with the same timestamps (m); infinity
// when they differ in length or timestamps.
// A trajectory scored against a ground-truth TUM file: SE(3) ATE, Sim(3) scale, estimated /
// true path length, associated poses.
struct GtScore {
  double ate_se3 = NAN, scale = NAN, path_ratio = NAN, ate_sim3 = NAN;
  size_t pairs = 0;
};
inline GtScore ScoreAgainst(const fs::path& groundtruth_tum, const Trajectory& traj) {
  const eval::PoseTrack gt = eval::ReadPoseTrack(groundtruth_tum);
  const eval::PoseTrack est = eval::PoseTrack::FromTrajectory(traj);
  eval::ApeOptions o;
  o.align = eval::AlignMode::kSe3;
  const auto a = eval::ComputeApe(gt, est, o);
  o.align = eval::AlignMode::kSim3;
  const auto b = eval::ComputeApe(gt, est, o);
  double lg = 0, le = 0;
  for (size_t i = 1; i < a.reference.size(); ++i) {
    lg += (a.reference.Position(i) - a.reference.Position(i - 1)).norm();
    le += (a.estimate.Position(i) - a.estimate.Position(i - 1)).norm();
  }
  return {a.stats.rmse, b.alignment.s, le / lg, b.stats.rmse, a.stats.count};
}

inline double MaxPositionDifference(const Trajectory& a, const Trajectory& b) {
  if (a.size() != b.size()) return INFINITY;
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].t != b[i].t) return INFINITY;
    m = std::max(m, (a[i].p - b[i].p).norm());
  }
  return m;
}

using test::JsonNumber;
using test::ReadAll;

}  // namespace serdp::lsdslam::stereo::testing
