#include "core/sonar_geometry.h"

#include <Eigen/Dense>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include <cmath>

#include "core/error.h"
#include "core/error_kinds.h"
#include "cv_read.h"

namespace serdp {

Eigen::Vector3d SonarPolarToCartesian(const SonarPolar& p) {
  const double c = std::cos(p.elevation);
  return {p.range * c * std::sin(p.bearing), -p.range * std::sin(p.elevation), p.range * c * std::cos(p.bearing)};
}

SonarPolar SonarCartesianToPolar(const Eigen::Vector3d& x) {
  SonarPolar p;
  p.range = x.norm();
  p.bearing = std::atan2(x.x(), x.z());
  p.elevation = std::atan2(-x.y(), std::hypot(x.x(), x.z()));
  return p;
}

SonarExtrinsic ReadSonarExtrinsic(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) throw IoError("extrinsic file not found: " + path.string());
  cv::FileStorage fs;
  try {
    fs.open(path.string(), cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw FormatError("cannot parse " + path.string() + ": " + e.err);  // OpenCV's text without its source location
  } catch (const std::exception& e) {
    throw FormatError("cannot parse " + path.string() + ": " + e.what());
  }
  if (!fs.isOpened()) throw FormatError("cannot parse " + path.string());
  cv::Mat r, t;
  detail::CvRead(path, [&] {
    detail::ReadSmallMat(fs["R"], r, 64, path, "R");
    detail::ReadSmallMat(fs["t"], t, 64, path, "t");
    r.convertTo(r, CV_64F);
    t.convertTo(t, CV_64F);
  });
  if (r.total() != 9 || t.total() != 3) throw FormatError(path.string() + ": expected R (3x3) and t (3x1)");
  SonarExtrinsic e;
  cv::cv2eigen(r.reshape(1, 3), e.R);
  cv::cv2eigen(t.reshape(1, 3), e.t);
  // NaN compares false everywhere: without this a NaN extrinsic passed and fused nothing.
  if (!e.R.allFinite() || !e.t.allFinite()) throw FormatError(path.string() + ": R and t must be finite numbers");
  if (std::abs(e.R.determinant() - 1.0) > 1e-3 || !(e.R.transpose() * e.R).isIdentity(1e-3))
    throw FormatError(path.string() + ": R is not a rotation");
  return e;
}

void WriteSonarExtrinsic(const std::filesystem::path& path, const SonarExtrinsic& e) {
  cv::FileStorage fs(path.string(), cv::FileStorage::WRITE);
  if (!fs.isOpened()) throw CantCreateError("cannot write " + path.string());
  cv::Mat r, t;
  cv::eigen2cv(e.R, r);
  cv::eigen2cv(e.t, t);
  fs << "R" << r << "t" << t;
}

}  // namespace serdp
