#pragma once
// Undistorted pinhole camera with per-pyramid-level intrinsics.
#include <Eigen/Core>

namespace serdp::lsdslam {

struct PinholeCamera {
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;

  // Level l halves the focal lengths; pixel centres map as c_l = (c + 0.5) / 2^l - 0.5.
  PinholeCamera Level(int l) const {
    const double f = 1.0 / static_cast<double>(1 << l);
    return PinholeCamera{width >> l, height >> l, fx * f, fy * f, (cx + 0.5) * f - 0.5, (cy + 0.5) * f - 0.5};
  }
  Eigen::Vector2d Project(const Eigen::Vector3d& p) const { return {fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy}; }
  // Ray with z = 1.
  Eigen::Vector3d Ray(double u, double v) const { return {(u - cx) / fx, (v - cy) / fy, 1.0}; }
  Eigen::Matrix3d K() const {
    Eigen::Matrix3d k;
    k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
    return k;
  }
  // Throws InvalidArgument unless sizes and focal lengths are positive and the size is a
  // multiple of 2^(levels-1) (every pyramid level must halve exactly).
  void Validate(int levels) const;
};

}  // namespace serdp::lsdslam
