#include "core/calibration_io.h"

#include <opencv2/core.hpp>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/error_kinds.h"
#include "cv_read.h"

namespace serdp {
namespace {

std::vector<double> ReadSeq(const cv::FileNode& n, const std::filesystem::path& path, const char* key) {
  if (n.empty() || !n.isSeq()) throw FormatError(path.string() + ": '" + key + "' missing or not a list");
  std::vector<double> v;
  for (const auto& e : n) v.push_back(static_cast<double>(e));
  return v;
}

struct EurocCamera {
  CameraIntrinsics cam;
  Eigen::Isometry3d T_B_S = Eigen::Isometry3d::Identity();
};

EurocCamera ReadEurocSensor(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) throw IoError("EuRoC sensor.yaml not found: " + path.string());
  cv::FileStorage fs;
  try {
    fs.open(path.string(), cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw FormatError(path.string() + ": not a readable YAML file: " + e.err);
  } catch (const std::exception& e) {
    throw FormatError(path.string() + ": not a readable YAML file: " + e.what());
  }
  if (!fs.isOpened()) throw FormatError(path.string() + ": not a readable YAML file");
  EurocCamera c;
  const auto res = ReadSeq(fs["resolution"], path, "resolution");
  const auto k = ReadSeq(fs["intrinsics"], path, "intrinsics");
  const auto d = ReadSeq(fs["distortion_coefficients"], path, "distortion_coefficients");
  if (res.size() != 2 || k.size() != 4 || d.size() < 4 || d.size() > 5)
    throw FormatError(path.string() + ": expected resolution [w, h], intrinsics [fu, fv, cu, cv], 4-5 distortion");
  const std::string model = static_cast<std::string>(fs["distortion_model"]);
  if (!model.empty() && model != "radial-tangential" && model != "radtan")
    throw FormatError(path.string() + ": distortion_model '" + model + "' is not supported (radial-tangential only)");
  // Checked before the cast: a double outside int's range is undefined behaviour (fuzz_calibration).
  for (double v : res)
    if (!(v >= 1 && v <= 65535 && v == std::floor(v)))
      throw FormatError(path.string() + ": resolution must be two integers in 1..65535");
  c.cam.width = static_cast<int>(res[0]);
  c.cam.height = static_cast<int>(res[1]);
  c.cam.fx = k[0], c.cam.fy = k[1], c.cam.cx = k[2], c.cam.cy = k[3];
  for (size_t i = 0; i < d.size(); ++i) c.cam.dist[i] = d[i];
  const auto t = ReadSeq(fs["T_BS"]["data"], path, "T_BS.data");
  if (t.size() != 16) throw FormatError(path.string() + ": T_BS.data needs 16 values");
  Eigen::Matrix4d M;
  for (int i = 0; i < 16; ++i) M(i / 4, i % 4) = t[static_cast<size_t>(i)];
  c.T_B_S.matrix() = M;
  c.cam.Validate();
  return c;
}

std::string Slurp(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open " + path.string());
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<double> RosData(const std::string& text, const std::string& key, const std::filesystem::path& path) {
  auto pos = text.find(key + ":");
  if (pos == std::string::npos) throw FormatError(path.string() + ": missing '" + key + "'");
  pos = text.find("data:", pos);
  const auto open = pos == std::string::npos ? pos : text.find('[', pos);
  const auto close = open == std::string::npos ? open : text.find(']', open);
  if (close == std::string::npos) throw FormatError(path.string() + ": '" + key + "' has no data list");
  std::string body = text.substr(open + 1, close - open - 1);
  for (char& ch : body)
    if (ch == ',') ch = ' ';
  std::istringstream is(body);
  std::vector<double> v;
  double x;
  while (is >> x) v.push_back(x);
  return v;
}

}  // namespace

StereoCalibration ReadEurocStereoCalibration(const std::filesystem::path& cam0_yaml,
                                             const std::filesystem::path& cam1_yaml) {
  const auto c0 = detail::CvRead(cam0_yaml, [&] { return ReadEurocSensor(cam0_yaml); });
  const auto c1 = detail::CvRead(cam1_yaml, [&] { return ReadEurocSensor(cam1_yaml); });
  StereoCalibration s;
  s.left = c0.cam;
  s.right = c1.cam;
  const Eigen::Isometry3d T_c1_c0 = c1.T_B_S.inverse() * c0.T_B_S;
  s.R = T_c1_c0.linear();
  s.T = T_c1_c0.translation();
  s.Validate();
  return s;
}

StereoCalibration ReadRosStereoPair(const std::filesystem::path& left_yaml, const std::filesystem::path& right_yaml) {
  StereoCalibration s;
  s.left = ReadRosCameraInfo(left_yaml);
  s.right = ReadRosCameraInfo(right_yaml);
  const std::string lt = Slurp(left_yaml), rt = Slurp(right_yaml);
  const auto rl = RosData(lt, "rectification_matrix", left_yaml);
  const auto rr = RosData(rt, "rectification_matrix", right_yaml);
  const auto pr = RosData(rt, "projection_matrix", right_yaml);
  if (rl.size() != 9 || rr.size() != 9 || pr.size() != 12)
    throw FormatError(left_yaml.string() + " / " + right_yaml.string() +
                      ": rectification_matrix needs 9 and projection_matrix 12 values");
  Eigen::Matrix3d Rl, Rr;
  for (int i = 0; i < 9; ++i)
    Rl(i / 3, i % 3) = rl[static_cast<size_t>(i)], Rr(i / 3, i % 3) = rr[static_cast<size_t>(i)];
  const double fx = pr[0], tx = pr[3];
  if (!(fx > 0) || tx == 0)
    throw FormatError(right_yaml.string() + ": projection_matrix has no baseline (P[0][3] = -fx * B must be non-zero)");
  // Rectified frames differ by x = B: X_rect_r = X_rect_l - (B, 0, 0), X_rect = R X_cam.
  const Eigen::Vector3d b(-tx / fx, 0, 0);
  s.R = Rr.transpose() * Rl;
  s.T = -Rr.transpose() * b;
  s.Validate();
  return s;
}

StereoCalibration LoadStereoCalibration(const std::string& spec) {
  namespace fs = std::filesystem;
  const auto comma = spec.find(',');
  if (comma != std::string::npos) return ReadRosStereoPair(spec.substr(0, comma), spec.substr(comma + 1));
  const fs::path p(spec);
  if (!fs::exists(p)) throw IoError("calibration not found: " + spec);
  if (fs::is_directory(p)) {
    if (fs::exists(p / "cam0" / "sensor.yaml"))
      return ReadEurocStereoCalibration(p / "cam0" / "sensor.yaml", p / "cam1" / "sensor.yaml");
    if (fs::exists(p / "mav0" / "cam0" / "sensor.yaml"))
      return ReadEurocStereoCalibration(p / "mav0" / "cam0" / "sensor.yaml", p / "mav0" / "cam1" / "sensor.yaml");
    throw IoError(spec + ": folder has no cam0/sensor.yaml (EuRoC)");
  }
  if (p.filename() == "sensor.yaml" && p.parent_path().filename() == "cam0")
    return ReadEurocStereoCalibration(p, p.parent_path().parent_path() / "cam1" / "sensor.yaml");
  return ReadStereoCalibration(p);
}

namespace {
TargetDescription ReadTarget(const std::filesystem::path& path) {
  cv::FileStorage fs;
  try {
    fs.open(path.string(), cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw FormatError("cannot parse " + path.string() + ": " + e.err);
  } catch (const std::exception& e) {
    throw FormatError("cannot parse " + path.string() + ": " + e.what());
  }
  TargetDescription t;
  if (fs["inner_corners_cols"].empty() || fs["inner_corners_rows"].empty() || fs["square_size"].empty())
    throw FormatError(path.string() + ": expected inner_corners_cols, inner_corners_rows, square_size");
  t.cols = static_cast<int>(fs["inner_corners_cols"]);
  t.rows = static_cast<int>(fs["inner_corners_rows"]);
  t.square = static_cast<double>(fs["square_size"]);
  const cv::FileNode r = fs["reflector_board"];
  if (!r.empty()) {
    std::vector<double> v;
    r >> v;
    if (v.size() != 3) throw FormatError(path.string() + ": reflector_board must have 3 numbers");
    t.reflector = {v[0], v[1], v[2]};
  }
  return t;
}
}  // namespace

TargetDescription ReadTargetDescription(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) throw IoError("target description not found: " + path.string());
  return detail::CvRead(path, [&] { return ReadTarget(path); });
}

StereoCalibration ParseStereoCalibration(const std::string& yaml_text, const std::string& what) {
  // The YAML reader works on files: go through a temporary one.
  static std::atomic<int> counter{0};
  const std::filesystem::path tmp =
      std::filesystem::temp_directory_path() /
      ("serdp_calib_" + std::to_string(::getpid()) + "_" + std::to_string(counter++) + ".yaml");
  {
    std::ofstream f(tmp);
    f << yaml_text;
    if (!f) throw CantCreateError("cannot write a temporary file for the calibration of " + what);
  }
  struct Remove {
    std::filesystem::path p;
    ~Remove() {
      std::error_code ec;
      std::filesystem::remove(p, ec);
    }
  } remove{tmp};
  try {
    return ReadStereoCalibration(tmp);
  } catch (const FormatError& e) {
    throw FormatError(what + ": " + e.what());
  } catch (const cv::Exception& e) {
    throw FormatError(what + ": not an OpenCV stereo calibration YAML (" + e.err + ")");
  }
}

}  // namespace serdp
