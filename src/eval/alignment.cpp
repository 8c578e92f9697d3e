#include "eval/alignment.h"

#include <Eigen/SVD>

#include "core/error.h"
#include "core/error_kinds.h"

namespace serdp::eval {

AlignMode ParseAlignMode(const std::string& name) {
  if (name == "none") return AlignMode::kNone;
  if (name == "se3") return AlignMode::kSe3;
  if (name == "sim3") return AlignMode::kSim3;
  throw InvalidArgument("unknown alignment '" + name + "' (expected none, se3 or sim3)");
}

std::string ToString(AlignMode mode) {
  switch (mode) {
    case AlignMode::kNone:
      return "none";
    case AlignMode::kSe3:
      return "se3";
    case AlignMode::kSim3:
      return "sim3";
  }
  return "?";
}

Eigen::Isometry3d Sim3::Apply(const Eigen::Isometry3d& pose) const {
  Eigen::Isometry3d out;
  out.matrix().setIdentity();
  out.linear() = R * pose.linear();
  out.translation() = s * (R * pose.translation()) + t;
  return out;
}

Sim3 Umeyama(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst, bool with_scale) {
  SERDP_CHECK_ARG(src.cols() == dst.cols(), "Umeyama: ", src.cols(), " source vs ", dst.cols(), " target points");
  SERDP_CHECK_THROW(src.cols() >= 2, InvalidData, "Umeyama: need at least 2 point pairs, got ", src.cols());
  const double n = static_cast<double>(src.cols());
  const Eigen::Vector3d mean_src = src.rowwise().mean();
  const Eigen::Vector3d mean_dst = dst.rowwise().mean();
  const Eigen::Matrix3Xd sc = src.colwise() - mean_src;
  const Eigen::Matrix3Xd dc = dst.colwise() - mean_dst;
  const double var_src = sc.squaredNorm() / n;
  SERDP_CHECK_THROW(var_src > 0, InvalidData, "Umeyama: all source points coincide");
  const Eigen::Matrix3d cov = dc * sc.transpose() / n;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d d = svd.singularValues();
  SERDP_CHECK_THROW(d(1) > 1e-12 * std::max(1.0, d(0)), InvalidData, "Umeyama: degenerate (collinear) point set");
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) S(2, 2) = -1;
  Sim3 out;
  out.R = svd.matrixU() * S * svd.matrixV().transpose();
  out.s = with_scale ? (d.asDiagonal() * S).trace() / var_src : 1.0;
  out.t = mean_dst - out.s * out.R * mean_src;
  return out;
}

}  // namespace serdp::eval
