#pragma once
// Umeyama least-squares alignment of point sets (Umeyama, PAMI 1991), as evo applies it to
// trajectory positions: find s, R, t minimising sum |dst_i - (s R src_i + t)|^2.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <string>

namespace serdp::eval {

enum class AlignMode { kNone, kSe3, kSim3 };
AlignMode ParseAlignMode(const std::string& name);  // "none", "se3", "sim3"
std::string ToString(AlignMode mode);

// dst = s * R * src + t.
struct Sim3 {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double s = 1.0;

  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return s * (R * p) + t; }
  // Applies to a world_from_cam pose: rotation R * R_pose, position s R p + t.
  Eigen::Isometry3d Apply(const Eigen::Isometry3d& pose) const;
};

// src and dst are 3xN with N >= 3 (N >= 2 suffices without rotation ambiguity, but the
// covariance must have rank >= 2). Throws InvalidArgument on size mismatch or degenerate
// input (all points identical).
Sim3 Umeyama(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst, bool with_scale);

}  // namespace serdp::eval
