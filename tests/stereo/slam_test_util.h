#pragma once
// Shared helpers of the stereo SLAM tests.
#include <gtest/gtest.h>

#include <spdlog/spdlog.h>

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
};

inline RunResult RunSequential(StereoSource& src, StereoSlamOptions o) {
  o.slam.threaded = false;
  const auto calib = src.Calibration();
  if (!calib) throw Error(src.Describe() + ": no calibration");
  StereoSlam slam(*calib, o);
  while (auto f = src.Next()) slam.ProcessFrame(f->timestamp, f->left, f->right);
  slam.Finish();
  return {slam.GetTrajectory(), slam.GetKeyframeTrajectory(), slam.GetKeyframeScales(), slam.GetPointCloud(),
          slam.timing()};
}

inline double JsonNumber(const std::string& json, const std::string& key) {
  const std::regex re("\"" + key + "\": ([-0-9.eE+]+)");
  std::smatch m;
  if (!std::regex_search(json, m, re)) return NAN;
  return std::stod(m[1]);
}

inline std::string ReadAll(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

}  // namespace serdp::lsdslam::stereo::testing
