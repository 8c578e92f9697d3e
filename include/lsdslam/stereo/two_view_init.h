#pragma once
// Monocular two-view initialisation: the first keyframe's depth from the first frame and a
// later one of the same camera. Corners of the first frame are tracked frame to frame (pyramidal
// Lucas-Kanade, forward-backward checked); once their parallax is large enough, the essential
// matrix (RANSAC) gives the relative pose with a unit baseline, the two frames are rectified as
// a stereo pair and matched densely (serdp's SGM), and the inverse depth is warped back into
// the first frame. Scale arbitrary: the result has mean inverse depth 1, as a mono keyframe.
// No second camera is used (docs/lsdslam.md, "Mono under head lights").
#include <opencv2/core.hpp>

#include <memory>
#include <string>

#include "lsdslam/camera.h"
#include "lsdslam/frame.h"
#include "lsdslam/lie.h"

namespace serdp::lsdslam::stereo {

struct TwoViewInitOptions {
  int max_corners = 800;  // tracked from the first frame (Shi-Tomasi)
  // Median triangulation angle of the inliers to accept a pair. On the sim orbit (320x240) 5 deg
  // gave 15.7 mm of Sim(3) ATE, 7-9 deg 6-10 mm, 10 deg 9.5 (21.3 at 640x480), 12 deg 4.3 (6.5).
  double min_parallax_deg = 12;
  double min_inlier_share = 0.5;  // of the corners still tracked
  int min_inliers = 80;
  double ransac_px = 1.0;  // essential-matrix RANSAC threshold, per 320 px of width
  // cv::stereoRectify alpha of the pair: 0 keeps only pixels valid in both, which beyond ~8 deg
  // of rotation leaves too little of the first frame; 0.5 kept a third of it matched.
  double rectify_alpha = 0.5;
  double min_density = 0.1;  // share of the first frame's pixels the pair must give a depth
  double sigma_d_px = 0.5;   // disparity noise of a confident SGM match
  void Validate() const;
};

// Inverse depth (source units) warped into another camera: target_from_source maps source
// points to target points (scale included), nearest surface per pixel, variance carried as
// LSD-SLAM's propagation does (var * (idepth_target / idepth_source)^4). With normalize, scaled
// to mean inverse depth 1.
DepthMeasurementImage WarpInverseDepth(const PinholeCamera& source, const ImageF& idepth, const ImageF& var,
                                       const PinholeCamera& target, const Sim3& target_from_source, bool normalize);

class TwoViewInitializer {
 public:
  // camera: the images' pinhole camera (undistorted). Throws InvalidArgument on bad options.
  TwoViewInitializer(const PinholeCamera& camera, const TwoViewInitOptions& options = {});
  ~TwoViewInitializer();

  // The next frame (8-bit grey, the camera's size); the first call sets the reference. True
  // once a pair passed the checks: depth() and pose are then final; later calls do nothing.
  bool Add(const cv::Mat& grey8);
  bool done() const;
  // First frame's inverse depth (mean 1) and variance; valid when done().
  const DepthMeasurementImage& depth() const;
  SE3 second_from_first() const;  // unit baseline
  int second_index() const;       // 0-based index of the frame paired with the first
  // One line: the last attempt's corners, inliers, parallax (for logs and failures).
  std::string Describe() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace serdp::lsdslam::stereo
