#include "core/camera.h"

#include <Eigen/Dense>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "core/error.h"
#include "core/error_kinds.h"
#include "cv_read.h"

namespace serdp {

Eigen::Matrix3d CameraIntrinsics::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

bool CameraIntrinsics::HasDistortion() const {
  for (double d : dist)
    if (d != 0.0) return true;
  return false;
}

Eigen::Vector2d CameraIntrinsics::Distort(const Eigen::Vector2d& xn) const {
  const double x = xn.x(), y = xn.y();
  const double r2 = x * x + y * y;
  const double k1 = dist[0], k2 = dist[1], p1 = dist[2], p2 = dist[3], k3 = dist[4];
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  return {x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x), y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y};
}

Eigen::Vector2d CameraIntrinsics::Undistort(const Eigen::Vector2d& xd) const {
  if (!HasDistortion()) return xd;
  Eigen::Vector2d x = xd;
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector2d err = Distort(x) - xd;
    x -= err;
    if (err.squaredNorm() < 1e-24) break;
  }
  return x;
}

Eigen::Vector2d CameraIntrinsics::Project(const Eigen::Vector3d& p) const {
  const Eigen::Vector2d d = Distort({p.x() / p.z(), p.y() / p.z()});
  return {fx * d.x() + cx, fy * d.y() + cy};
}

Eigen::Vector3d CameraIntrinsics::Unproject(const Eigen::Vector2d& px) const {
  const Eigen::Vector2d n = Undistort({(px.x() - cx) / fx, (px.y() - cy) / fy});
  return {n.x(), n.y(), 1.0};
}

void CameraIntrinsics::Validate() const {
  SERDP_CHECK_ARG(width > 0 && height > 0, "camera image size must be positive, got ", width, "x", height);
  SERDP_CHECK_ARG(fx > 0 && fy > 0, "camera focal lengths must be positive, got fx=", fx, " fy=", fy);
  bool finite = std::isfinite(fx) && std::isfinite(fy) && std::isfinite(cx) && std::isfinite(cy);
  for (double d : dist) finite = finite && std::isfinite(d);
  SERDP_CHECK_ARG(finite, "camera intrinsics and distortion must be finite numbers");
}

static Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

Eigen::Matrix3d StereoCalibration::Essential() const { return Skew(T) * R; }

Eigen::Matrix3d StereoCalibration::Fundamental() const {
  return right.K().inverse().transpose() * Essential() * left.K().inverse();
}

void StereoCalibration::Validate() const {
  left.Validate();
  right.Validate();
  SERDP_CHECK_ARG(R.allFinite() && T.allFinite(), "stereo R and T must be finite numbers");
  SERDP_CHECK_ARG(std::abs(R.determinant() - 1.0) < 1e-3, "stereo R is not a rotation (det ", R.determinant(), ")");
  SERDP_CHECK_ARG(Baseline() > 0, "stereo baseline is zero");
}

namespace {

cv::FileStorage OpenRead(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) throw IoError("calibration file not found: " + path.string());
  cv::FileStorage fs;
  try {
    fs.open(path.string(), cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw FormatError("cannot parse " + path.string() + ": " + e.err);
  } catch (const std::exception& e) {
    throw FormatError("cannot parse " + path.string() + ": " + e.what());
  }
  if (!fs.isOpened()) throw FormatError("cannot parse " + path.string() + " as OpenCV YAML/XML");
  return fs;
}

template <int R, int C>
Eigen::Matrix<double, R, C> ReadMat(const cv::FileStorage& fs, const std::filesystem::path& path,
                                    std::initializer_list<const char*> names) {
  for (const char* name : names) {
    cv::FileNode node = fs[name];
    if (node.empty()) continue;
    cv::Mat m;
    detail::ReadSmallMat(node, m, 64, path, name);
    if (m.empty()) continue;
    m.convertTo(m, CV_64F);
    if (m.total() != static_cast<size_t>(R * C))
      throw FormatError(path.string() + ": '" + name + "' has " + std::to_string(m.total()) + " elements, expected " +
                        std::to_string(R * C));
    m = m.reshape(1, R);
    Eigen::Matrix<double, R, C> out;
    cv::cv2eigen(m, out);
    return out;
  }
  throw FormatError(path.string() + ": missing '" + *names.begin() + "'");
}

void ReadDistortion(const cv::FileStorage& fs, const char* name, CameraIntrinsics& cam,
                    const std::filesystem::path& path) {
  cv::FileNode node = fs[name];
  if (node.empty()) return;
  cv::Mat d;
  detail::ReadSmallMat(node, d, 64, path, name);
  d.convertTo(d, CV_64F);
  for (size_t i = 0; i < std::min<size_t>(5, d.total()); ++i) cam.dist[i] = d.at<double>(static_cast<int>(i));
}

void SetK(CameraIntrinsics& cam, const Eigen::Matrix3d& k) {
  cam.fx = k(0, 0);
  cam.fy = k(1, 1);
  cam.cx = k(0, 2);
  cam.cy = k(1, 2);
}

cv::Mat ToCv(const Eigen::MatrixXd& m) {
  cv::Mat out;
  cv::eigen2cv(m, out);
  return out;
}

}  // namespace

namespace {
StereoCalibration ReadStereo(const std::filesystem::path& path) {
  cv::FileStorage fs = OpenRead(path);
  StereoCalibration c;
  SetK(c.left, ReadMat<3, 3>(fs, path, {"K1", "M1"}));
  SetK(c.right, ReadMat<3, 3>(fs, path, {"K2", "M2"}));
  ReadDistortion(fs, "D1", c.left, path);
  ReadDistortion(fs, "D2", c.right, path);
  c.R = ReadMat<3, 3>(fs, path, {"R"});
  c.T = ReadMat<3, 1>(fs, path, {"T"});
  int w = 0, h = 0;
  if (!fs["image_width"].empty()) {
    fs["image_width"] >> w;
    fs["image_height"] >> h;
  } else {
    for (const char* key : {"image_size", "size", "imageSize"}) {
      cv::FileNode n = fs[key];
      if (!n.empty() && n.isSeq() && n.size() == 2) {
        w = static_cast<int>(n[0]);
        h = static_cast<int>(n[1]);
        break;
      }
    }
  }
  if (w <= 0 || h <= 0) throw FormatError(path.string() + ": missing image size (image_width/image_height)");
  c.left.width = c.right.width = w;
  c.left.height = c.right.height = h;
  try {
    c.Validate();
  } catch (const InvalidArgument& e) {
    throw FormatError(path.string() + ": " + e.what());
  }
  return c;
}
}  // namespace

StereoCalibration ReadStereoCalibration(const std::filesystem::path& path) {
  return detail::CvRead(path, [&] { return ReadStereo(path); });
}

void WriteStereoCalibration(const std::filesystem::path& path, const StereoCalibration& c) {
  cv::FileStorage fs(path.string(), cv::FileStorage::WRITE);
  if (!fs.isOpened()) throw CantCreateError("cannot write " + path.string());
  fs << "image_width" << c.left.width << "image_height" << c.left.height;
  fs << "K1" << ToCv(c.left.K());
  fs << "D1" << ToCv(Eigen::Map<const Eigen::Matrix<double, 1, 5>>(c.left.dist.data()));
  fs << "K2" << ToCv(c.right.K());
  fs << "D2" << ToCv(Eigen::Map<const Eigen::Matrix<double, 1, 5>>(c.right.dist.data()));
  fs << "R" << ToCv(c.R) << "T" << ToCv(c.T);
  fs << "E" << ToCv(c.Essential()) << "F" << ToCv(c.Fundamental());
}

// camera_info YAML is plain YAML (not OpenCV's %YAML:1.0 dialect): write and parse it by hand.
namespace {
std::vector<double> ParseDataList(const std::string& text, const std::string& key, const std::filesystem::path& path) {
  auto pos = text.find(key + ":");
  if (pos == std::string::npos) throw FormatError(path.string() + ": missing '" + key + "'");
  pos = text.find("data:", pos);
  auto open = text.find('[', pos);
  auto close = text.find(']', open);
  if (pos == std::string::npos || open == std::string::npos || close == std::string::npos)
    throw FormatError(path.string() + ": '" + key + "' has no data list");
  std::vector<double> out;
  std::string body = text.substr(open + 1, close - open - 1);
  for (char& ch : body)
    if (ch == ',') ch = ' ';
  std::istringstream is(body);
  double v;
  while (is >> v) out.push_back(v);
  return out;
}

int ParseInt(const std::string& text, const std::string& key, const std::filesystem::path& path) {
  auto pos = text.find(key + ":");
  if (pos == std::string::npos) throw FormatError(path.string() + ": missing '" + key + "'");
  // std::stoi throws std::invalid_argument / out_of_range, which are not a file's error kind.
  const std::string rest = text.substr(pos + key.size() + 1);
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(rest.c_str(), &end, 10);
  if (end == rest.c_str() || errno == ERANGE || v < INT_MIN || v > INT_MAX)
    throw FormatError(path.string() + ": '" + key + "' is not an integer");
  return static_cast<int>(v);
}

void WriteMatrix(std::ostream& os, const char* name, int rows, int cols, const double* data) {
  os << name << ":\n  rows: " << rows << "\n  cols: " << cols << "\n  data: [";
  for (int i = 0; i < rows * cols; ++i) os << (i ? ", " : "") << data[i];
  os << "]\n";
}
}  // namespace

CameraIntrinsics ReadRosCameraInfo(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open " + path.string());
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  CameraIntrinsics cam;
  cam.width = ParseInt(text, "image_width", path);
  cam.height = ParseInt(text, "image_height", path);
  auto k = ParseDataList(text, "camera_matrix", path);
  if (k.size() != 9) throw FormatError(path.string() + ": camera_matrix needs 9 values");
  cam.fx = k[0];
  cam.cx = k[2];
  cam.fy = k[4];
  cam.cy = k[5];
  auto d = ParseDataList(text, "distortion_coefficients", path);
  for (size_t i = 0; i < std::min<size_t>(5, d.size()); ++i) cam.dist[i] = d[i];
  cam.Validate();
  return cam;
}

void WriteRosCameraInfo(const std::filesystem::path& path, const CameraIntrinsics& cam, const std::string& name,
                        const Eigen::Matrix3d& rect, const Eigen::Matrix<double, 3, 4>* projection) {
  std::ofstream os(path);
  if (!os) throw CantCreateError("cannot write " + path.string());
  os << std::setprecision(12);
  os << "image_width: " << cam.width << "\nimage_height: " << cam.height << "\ncamera_name: " << name << "\n";
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> k = cam.K();
  WriteMatrix(os, "camera_matrix", 3, 3, k.data());
  os << "distortion_model: plumb_bob\n";
  WriteMatrix(os, "distortion_coefficients", 1, 5, cam.dist.data());
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> r = rect;
  WriteMatrix(os, "rectification_matrix", 3, 3, r.data());
  Eigen::Matrix<double, 3, 4, Eigen::RowMajor> p = Eigen::Matrix<double, 3, 4>::Zero();
  if (projection) {
    p = *projection;
  } else {
    p.leftCols<3>() = cam.K();
  }
  WriteMatrix(os, "projection_matrix", 3, 4, p.data());
  if (!os) throw WriteError("write failed: " + path.string());
}

}  // namespace serdp
