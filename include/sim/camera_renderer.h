#pragma once
// Stereo camera rendering by ray casting the analytic scene: pinhole + radial-tangential
// distortion, Lambertian shading from the head's two lights with inverse-square falloff,
// water attenuation and backscatter, exposure/pixel noise and optional motion blur.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <memory>

#include "core/camera.h"
#include "core/time.h"
#include "sim/motion.h"
#include "sim/scene.h"

namespace serdp {
class YamlWriter;
}

namespace serdp::sim {

struct StereoRigOptions {
  int width = 640;  // pixels (up to 1920x1080 and beyond)
  int height = 480;
  double focal_px = 0;     // focal length [px]; 0 = 0.85 * width (about 61 deg horizontal FOV)
  double baseline = 0.15;  // metres; right camera at +baseline along left x, same orientation
  std::array<double, 5> dist{-0.06, 0.015, 0.0004, -0.0003, 0.0};  // k1 k2 p1 p2 k3 (both cameras)
  double fps = 30;                                                 // frame rate [Hz]
  double light_power = 0.5;    // radiance of a white surface 1 m in front of one light
  double light_spread = 0.18;  // lights at x = baseline/2 +- light_spread, 5 cm below the cameras
  double ambient = 0.03;       // non-directional light (fraction of white)
  double exposure = 1.0;       // global gain on radiance before quantization
  double gain_jitter = 0.01;   // per-frame exposure noise (relative sigma)
  double read_noise = 1.5;     // per-pixel Gaussian noise sigma [8-bit grey levels]
  double shot_noise = 0.5;     // + sqrt(shot_noise * level) [grey levels]
  double exposure_time = 0;    // shutter time [s] for motion blur; 0 = no blur
  int blur_samples = 5;        // sub-frames averaged when exposure_time > 0
  double turbidity = 0;        // attenuation coefficient c [1/m]; 0 = clear water
  double backscatter = 0.35;   // veiling-light level reached at infinite distance (fraction of white)
  double max_distance = 20;    // rays longer than this hit nothing (open-water scenes)
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml

  // Intrinsics of each camera and the rig (R = I, T = (-baseline, 0, 0)).
  CameraIntrinsics Intrinsics() const;
  StereoCalibration Calibration() const;
};

struct StereoFrame {
  int64_t index = 0;
  Timestamp t;          // capture time on the sensor head's clock
  double sim_time = 0;  // seconds since the start of the motion
  cv::Mat left, right;  // CV_8UC1, distorted images as a real camera records them
  cv::Mat depth;        // CV_32FC1, z-depth in the left camera frame [m]; 0 = no surface
  cv::Mat disparity;    // CV_32FC1, rectified disparity fx * baseline / depth [px]; 0 = none
  Eigen::Isometry3d world_from_left = Eigen::Isometry3d::Identity();
};

class StereoRenderer {
 public:
  StereoRenderer(const Scene& scene, const StereoRigOptions& options);
  ~StereoRenderer();
  StereoRenderer(const StereoRenderer&) = delete;
  StereoRenderer& operator=(const StereoRenderer&) = delete;

  // Renders both cameras at motion time t (seconds). Deterministic for (seed, index).
  // parallel = false runs on the calling thread only.
  StereoFrame Render(const Motion& motion, double t, uint64_t seed, int64_t index, bool parallel = true) const;
  // One camera (0 = left, 1 = right) at a fixed head pose, noise-free linear radiance [0..1+]
  // plus z-depth. Used by Render and by tests.
  void RenderLinear(const Eigen::Isometry3d& world_from_left, int camera, cv::Mat* radiance, cv::Mat* depth,
                    bool parallel = true) const;

  const StereoRigOptions& options() const;
  const StereoCalibration& calibration() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace serdp::sim
