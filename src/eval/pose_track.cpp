#include "eval/pose_track.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/error_kinds.h"

namespace serdp::eval {
namespace {

std::string Where(const std::filesystem::path& path, int lineno) {
  return path.string() + ":" + std::to_string(lineno);
}

bool IsDataLine(const std::string& line) {
  auto first = line.find_first_not_of(" \t\r");
  return first != std::string::npos && line[first] != '#';
}

std::vector<std::string> SplitFields(const std::string& line, char sep) {
  std::vector<std::string> out;
  if (sep == ',') {
    std::stringstream ss(line);
    std::string f;
    while (std::getline(ss, f, ',')) out.push_back(f);
  } else {
    std::istringstream is(line);
    std::string f;
    while (is >> f) out.push_back(f);
  }
  return out;
}

bool ParseDouble(const std::string& s, double* v) {
  const char* b = s.c_str();
  char* e = nullptr;
  *v = std::strtod(b, &e);
  if (e == b) return false;
  while (*e == ' ' || *e == '\t' || *e == '\r') ++e;
  return *e == '\0';
}

std::ifstream OpenOrThrow(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open trajectory " + path.string());
  return in;
}

}  // namespace

void PoseTrack::Add(double t, const Eigen::Isometry3d& pose) {
  stamps.push_back(t);
  poses.push_back(pose);
}

PoseTrack PoseTrack::Subset(const std::vector<size_t>& ids) const {
  PoseTrack out;
  out.has_stamps = has_stamps;
  out.stamps.reserve(ids.size());
  out.poses.reserve(ids.size());
  for (size_t i : ids) out.Add(stamps.at(i), poses.at(i));
  return out;
}

PoseTrack PoseTrack::FromTrajectory(const Trajectory& traj) {
  PoseTrack out;
  for (const auto& s : traj) out.Add(s.t, s.Pose());
  return out;
}

Trajectory PoseTrack::ToTrajectory() const {
  Trajectory out;
  out.reserve(size());
  for (size_t i = 0; i < size(); ++i) {
    Eigen::Isometry3d T = poses[i];
    StampedPose s;
    s.t = stamps[i];
    s.q = Eigen::Quaterniond(T.linear()).normalized();
    s.p = T.translation();
    out.push_back(s);
  }
  return out;
}

TrajectoryFormat ParseTrajectoryFormat(const std::string& name) {
  if (name == "auto") return TrajectoryFormat::kAuto;
  if (name == "tum") return TrajectoryFormat::kTum;
  if (name == "euroc") return TrajectoryFormat::kEuroc;
  if (name == "kitti") return TrajectoryFormat::kKitti;
  throw InvalidArgument("unknown trajectory format '" + name + "' (expected auto, tum, euroc or kitti)");
}

std::string ToString(TrajectoryFormat format) {
  switch (format) {
    case TrajectoryFormat::kAuto:
      return "auto";
    case TrajectoryFormat::kTum:
      return "tum";
    case TrajectoryFormat::kEuroc:
      return "euroc";
    case TrajectoryFormat::kKitti:
      return "kitti";
  }
  return "?";
}

TrajectoryFormat DetectTrajectoryFormat(const std::filesystem::path& path) {
  std::ifstream in = OpenOrThrow(path);
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.rfind("#timestamp", 0) == 0) return TrajectoryFormat::kEuroc;
    if (!IsDataLine(line)) continue;
    if (line.find(',') != std::string::npos) {
      if (SplitFields(line, ',').size() >= 8) return TrajectoryFormat::kEuroc;
      break;
    }
    const size_t n = SplitFields(line, ' ').size();
    if (n == 12) return TrajectoryFormat::kKitti;
    if (n == 8) return TrajectoryFormat::kTum;
    throw FormatError(Where(path, lineno) + ": cannot detect trajectory format: " + std::to_string(n) +
                      " fields (TUM has 8, KITTI 12, EuRoC CSV >= 8 comma-separated)");
  }
  throw FormatError(path.string() + ": cannot detect trajectory format (no data line)");
}

PoseTrack ReadEurocTrajectory(const std::filesystem::path& path) {
  std::ifstream in = OpenOrThrow(path);
  PoseTrack out;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (!IsDataLine(line)) continue;
    auto f = SplitFields(line, ',');
    if (f.size() < 8)
      throw FormatError(Where(path, lineno) + ": expected >= 8 comma-separated fields 't_ns,px,py,pz,qw,qx,qy,qz'");
    // Integer nanoseconds: parse as integer to keep full precision.
    long long ns = 0;
    try {
      size_t used = 0;
      ns = std::stoll(f[0], &used);
    } catch (const std::exception&) {
      throw FormatError(Where(path, lineno) + ": timestamp '" + f[0] + "' is not integer nanoseconds");
    }
    double v[7];
    for (int k = 0; k < 7; ++k)
      if (!ParseDouble(f[static_cast<size_t>(k) + 1], &v[k]))
        throw FormatError(Where(path, lineno) + ": field " + std::to_string(k + 2) + " is not a number");
    Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
    if (q.norm() < 1e-9) throw FormatError(Where(path, lineno) + ": zero quaternion");
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q.normalized().toRotationMatrix();
    T.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
    out.Add(static_cast<double>(ns) * 1e-9, T);
  }
  return out;
}

void WriteEurocTrajectory(const std::filesystem::path& path, const PoseTrack& track) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw CantCreateError("cannot write trajectory " + path.string());
  std::fprintf(f, "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z []\n");
  for (size_t i = 0; i < track.size(); ++i) {
    const Eigen::Quaterniond q(track.poses[i].linear());
    const Eigen::Vector3d p = track.poses[i].translation();
    std::fprintf(f, "%lld,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", std::llround(track.stamps[i] * 1e9), p.x(), p.y(),
                 p.z(), q.w(), q.x(), q.y(), q.z());
  }
  if (std::fclose(f) != 0) throw WriteError("write failed: " + path.string());
}

PoseTrack ReadKittiTrajectory(const std::filesystem::path& path, const std::optional<std::filesystem::path>& times) {
  std::ifstream in = OpenOrThrow(path);
  PoseTrack out;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (!IsDataLine(line)) continue;
    auto f = SplitFields(line, ' ');
    if (f.size() != 12)
      throw FormatError(Where(path, lineno) + ": expected 12 numbers (3x4 row-major pose), got " +
                        std::to_string(f.size()));
    Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
    for (int k = 0; k < 12; ++k)
      if (!ParseDouble(f[static_cast<size_t>(k)], &M(k / 4, k % 4)))
        throw FormatError(Where(path, lineno) + ": field " + std::to_string(k + 1) + " is not a number");
    Eigen::Isometry3d T;
    T.matrix() = M;
    out.Add(static_cast<double>(out.size()), T);
  }
  if (!times) {
    out.has_stamps = false;
    spdlog::debug("{}: no KITTI times file; matching by pose index", path.string());
    return out;
  }
  std::ifstream tin(*times);
  if (!tin) throw IoError("cannot open KITTI times file " + times->string());
  std::vector<double> stamps;
  lineno = 0;
  while (std::getline(tin, line)) {
    ++lineno;
    if (!IsDataLine(line)) continue;
    double t;
    auto fields = SplitFields(line, ' ');
    if (fields.size() != 1 || !ParseDouble(fields[0], &t))
      throw FormatError(Where(*times, lineno) + ": expected one time in seconds");
    stamps.push_back(t);
  }
  if (stamps.size() != out.size())
    throw FormatError(times->string() + ": " + std::to_string(stamps.size()) + " times for " +
                      std::to_string(out.size()) + " poses in " + path.string());
  out.stamps = std::move(stamps);
  out.has_stamps = true;
  return out;
}

void WriteKittiTrajectory(const std::filesystem::path& path, const PoseTrack& track,
                          const std::optional<std::filesystem::path>& times) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw CantCreateError("cannot write trajectory " + path.string());
  for (const auto& T : track.poses) {
    const Eigen::Matrix4d& M = T.matrix();
    for (int k = 0; k < 12; ++k) std::fprintf(f, k ? " %.9e" : "%.9e", M(k / 4, k % 4));
    std::fprintf(f, "\n");
  }
  if (std::fclose(f) != 0) throw WriteError("write failed: " + path.string());
  if (!times) return;
  FILE* t = std::fopen(times->c_str(), "w");
  if (!t) throw CantCreateError("cannot write KITTI times " + times->string());
  for (double s : track.stamps) std::fprintf(t, "%.9f\n", s);
  if (std::fclose(t) != 0) throw WriteError("write failed: " + times->string());
}

std::optional<std::filesystem::path> FindKittiTimes(const std::filesystem::path& poses_path) {
  const auto dir = poses_path.parent_path();
  const auto a = dir / (poses_path.stem().string() + "_times.txt");
  if (std::filesystem::exists(a)) return a;
  const auto b = dir / "times.txt";
  if (std::filesystem::exists(b) && b != poses_path) return b;
  return std::nullopt;
}

PoseTrack ReadPoseTrack(const std::filesystem::path& path, const ReadOptions& options) {
  if (!std::filesystem::exists(path)) throw IoError("trajectory not found: " + path.string());
  TrajectoryFormat fmt = options.format;
  if (fmt == TrajectoryFormat::kAuto) fmt = DetectTrajectoryFormat(path);
  switch (fmt) {
    case TrajectoryFormat::kTum:
      return PoseTrack::FromTrajectory(ReadTumTrajectory(path));
    case TrajectoryFormat::kEuroc:
      return ReadEurocTrajectory(path);
    case TrajectoryFormat::kKitti:
      return ReadKittiTrajectory(path, options.kitti_times ? options.kitti_times : FindKittiTimes(path));
    case TrajectoryFormat::kAuto:
      break;
  }
  throw InvalidArgument("unresolved trajectory format");
}

}  // namespace serdp::eval
