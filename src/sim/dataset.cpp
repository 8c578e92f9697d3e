#include "sim/dataset.h"

#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <iomanip>
#include <random>
#include <sstream>

#include "core/camera.h"
#include "core/error.h"
#include "core/error_kinds.h"
#include "core/image_writer.h"
#include "core/progress.h"
#include "core/sonar_geometry.h"
#include "core/trajectory.h"
#include "core/yaml.h"

namespace serdp::sim {
namespace fs = std::filesystem;
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// k-th element (k >= 1) of the van der Corput sequence in the given base, in [0, 1).
double VanDerCorput(int k, int base) {
  double v = 0, f = 1.0 / base;
  for (; k > 0; k /= base, f /= base) v += f * (k % base);
  return v;
}

void MakeDirs(const fs::path& p) {
  std::error_code ec;
  fs::create_directories(p, ec);
  if (ec) throw CantCreateError("cannot create directory " + p.string() + ": " + ec.message());
}

std::ofstream OpenOut(const fs::path& p) {
  std::ofstream f(p, std::ios::binary);
  if (!f) throw CantCreateError("cannot create " + p.string());
  f << std::setprecision(17);
  return f;
}

void WriteSensorYaml(const fs::path& p, const CameraIntrinsics& k, const Eigen::Isometry3d& body_from_sensor,
                     double fps, const std::string& comment) {
  std::ofstream f = OpenOut(p);
  f << "%YAML:1.0\n# EuRoC-style camera description (body frame = left camera)\n";
  f << "sensor_type: camera\ncomment: " << comment << "\n";
  f << "T_BS:\n  cols: 4\n  rows: 4\n  data: [";
  const Eigen::Matrix4d m = body_from_sensor.matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) f << m(r, c) << (r == 3 && c == 3 ? "" : ", ");
  f << "]\n";
  f << "rate_hz: " << fps << "\nresolution: [" << k.width << ", " << k.height << "]\n";
  f << "camera_model: pinhole\nintrinsics: [" << k.fx << ", " << k.fy << ", " << k.cx << ", " << k.cy << "]\n";
  f << "distortion_model: radial-tangential\ndistortion_coefficients: [" << k.dist[0] << ", " << k.dist[1] << ", "
    << k.dist[2] << ", " << k.dist[3] << "]\n";
  if (!f) throw WriteError("write failed: " + p.string());
}

cv::Mat DepthTo16(const cv::Mat& depth) {
  cv::Mat out(depth.size(), CV_16U);
  for (int y = 0; y < depth.rows; ++y) {
    const float* d = depth.ptr<float>(y);
    uint16_t* o = out.ptr<uint16_t>(y);
    for (int x = 0; x < depth.cols; ++x)
      o[x] = static_cast<uint16_t>(std::clamp(std::lround(d[x] * 10000.0), 0L, 65535L));
  }
  return out;
}

cv::Mat DisparityTo16(const cv::Mat& disp) {
  cv::Mat out(disp.size(), CV_16U);
  for (int y = 0; y < disp.rows; ++y) {
    const float* d = disp.ptr<float>(y);
    uint16_t* o = out.ptr<uint16_t>(y);
    for (int x = 0; x < disp.cols; ++x) o[x] = static_cast<uint16_t>(std::clamp(std::lround(d[x] * 256.0), 0L, 65535L));
  }
  return out;
}

struct Layout {
  fs::path cam0, cam1, depth0, disp0, sonar;
  std::ofstream cam0_csv, cam1_csv, depth_csv, disp_csv, gt_csv, ping_csv, raw;
};

Layout MakeLayout(const fs::path& dir, bool depth) {
  Layout l;
  l.cam0 = dir / "mav0" / "cam0";
  l.cam1 = dir / "mav0" / "cam1";
  l.depth0 = dir / "mav0" / "depth0";
  l.disp0 = dir / "mav0" / "disp0";
  l.sonar = dir / "sonar";
  MakeDirs(l.cam0 / "data");
  MakeDirs(l.cam1 / "data");
  MakeDirs(l.sonar / "images");
  MakeDirs(dir / "mav0" / "state_groundtruth_estimate0");
  l.cam0_csv = OpenOut(l.cam0 / "data.csv");
  l.cam1_csv = OpenOut(l.cam1 / "data.csv");
  l.cam0_csv << "#timestamp [ns],filename\n";
  l.cam1_csv << "#timestamp [ns],filename\n";
  if (depth) {
    MakeDirs(l.depth0 / "data");
    MakeDirs(l.disp0 / "data");
    l.depth_csv = OpenOut(l.depth0 / "data.csv");
    l.disp_csv = OpenOut(l.disp0 / "data.csv");
    l.depth_csv << "#timestamp [ns],filename\n";
    l.disp_csv << "#timestamp [ns],filename\n";
  }
  l.gt_csv = OpenOut(dir / "mav0" / "state_groundtruth_estimate0" / "data.csv");
  l.gt_csv << "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z []\n";
  l.ping_csv = OpenOut(l.sonar / "pings.csv");
  l.ping_csv << "#ping_id,timestamp [ns],offset [bytes],size [bytes]\n";
  l.raw = OpenOut(l.sonar / "pings.raw");
  return l;
}

void WriteCommon(const SensorHead& head, const fs::path& dir, const Layout& l) {
  const StereoCalibration& calib = head.calibration();
  WriteStereoCalibration(dir / "calibration.yaml", calib);
  WriteSonarExtrinsic(dir / "sonar_extrinsic.yaml", head.extrinsic());
  WriteSceneSpec(dir / "scene.yaml", head.options().scene);
  Eigen::Isometry3d right_from_left = Eigen::Isometry3d::Identity();
  right_from_left.linear() = calib.R;
  right_from_left.translation() = calib.T;
  const double fps = head.options().cameras.fps;
  WriteSensorYaml(l.cam0 / "sensor.yaml", calib.left, Eigen::Isometry3d::Identity(), fps, "simulated left camera");
  WriteSensorYaml(l.cam1 / "sensor.yaml", calib.right, right_from_left.inverse(), fps, "simulated right camera");
}

void WriteFrame(const StereoFrame& f, Layout& l, ImageWriterPool& png, bool depth) {
  const std::string name = std::to_string(f.t.ns) + ".png";
  png.Write(l.cam0 / "data" / name, f.left);
  png.Write(l.cam1 / "data" / name, f.right);
  l.cam0_csv << f.t.ns << "," << name << "\n";
  l.cam1_csv << f.t.ns << "," << name << "\n";
  if (depth) {
    png.Write(l.depth0 / "data" / name, DepthTo16(f.depth));
    png.Write(l.disp0 / "data" / name, DisparityTo16(f.disparity));
    l.depth_csv << f.t.ns << "," << name << "\n";
    l.disp_csv << f.t.ns << "," << name << "\n";
  }
  const Eigen::Quaterniond q(f.world_from_left.linear());
  const Eigen::Vector3d p = f.world_from_left.translation();
  l.gt_csv << f.t.ns << "," << p.x() << "," << p.y() << "," << p.z() << "," << q.w() << "," << q.x() << "," << q.y()
           << "," << q.z() << "\n";
}

void WritePing(const SonarFrame& s, const oculus::FireConfig& cfg, Layout& l, uint64_t* offset, ImageWriterPool* png) {
  const oculus::Bytes msg = ToOculusMessage(s, cfg);
  // Preview: the polar image as stored (rows = range bins, cols = beams).
  if (png) png->Write(l.sonar / "images" / (std::to_string(s.t.ns) + ".png"), s.intensity);
  l.raw.write(reinterpret_cast<const char*>(msg.data()), static_cast<std::streamsize>(msg.size()));
  l.ping_csv << s.ping_id << "," << s.t.ns << "," << *offset << "," << msg.size() << "\n";
  *offset += msg.size();
}

void CheckStreams(const Layout& l, const fs::path& dir) {
  for (const std::ofstream* s : {&l.cam0_csv, &l.cam1_csv, &l.gt_csv, &l.ping_csv, &l.raw})
    if (!*s) throw WriteError("write failed in " + dir.string() + " (disk full?)");
}

}  // namespace

void DatasetOptions::Validate() const {
  head.Validate();
  SERDP_CHECK_ARG(frames >= 1 && frames <= 1000000, "frames must be in [1, 1000000], got ", frames);
  SERDP_CHECK_ARG(png_compression >= 0 && png_compression <= 9, "png_compression must be in [0, 9]");
  SERDP_CHECK_ARG(ply_spacing >= 0.001, "ply_spacing must be >= 1 mm");
}

namespace {
// The head and gantry options live in sensor_head.h / motion.h; described here for the data set.
void DescribeGantry(YamlWriter& y, const GantryOptions& g) {
  y.Field("pivot", std::vector<double>{g.pivot.x(), g.pivot.y()});
  y.Field("head_height", g.head_height);
  y.Field("arm_radius", g.arm_radius);
  y.Field("arm_yaw_start_deg", g.arm_yaw_start_deg);
  y.Field("arm_yaw_end_deg", g.arm_yaw_end_deg);
  y.Field("head_yaw_deg", g.head_yaw_deg);
  y.Field("head_yaw_sweep_deg", g.head_yaw_sweep_deg);
  y.Field("head_pitch_deg", g.head_pitch_deg);
  y.Field("slide_start", g.slide_start);
  y.Field("slide_end", g.slide_end);
  y.Field("slide_direction", std::vector<double>{g.slide_direction.x(), g.slide_direction.y()});
  y.Field("duration", g.duration);
  y.Field("wobble_deg", g.wobble_deg);
  y.Field("wobble_m", g.wobble_m);
  y.Field("wobble_hz", g.wobble_hz);
}

void DescribeHead(YamlWriter& y, const SensorHeadOptions& h) {
  y.Field("scene", h.scene.name);
  y.Begin("gantry");
  DescribeGantry(y, h.gantry);
  y.End();
  y.Field("trajectory_poses", static_cast<int64_t>(h.trajectory.size()));
  y.Section("cameras", h.cameras);
  y.Section("sonar", h.sonar);
  y.Field("extrinsic_R", std::vector<double>(h.extrinsic.R.data(), h.extrinsic.R.data() + 9));  // column-major
  y.Field("extrinsic_t", std::vector<double>{h.extrinsic.t.x(), h.extrinsic.t.y(), h.extrinsic.t.z()});
  y.Field("sonar_rate", h.sonar_rate);
  y.Field("seed", h.seed);
  y.Field("parallel", h.parallel);
  y.Field("realtime", h.realtime);
}
}  // namespace

void DatasetOptions::Describe(YamlWriter& y) const {
  y.Begin("head");
  DescribeHead(y, head);
  y.End();
  y.Field("frames", frames);
  y.Field("write_depth", write_depth);
  y.Field("write_ply", write_ply);
  y.Field("ply_spacing", ply_spacing);
  y.Field("png_compression", png_compression);
  y.Field("start_ns", static_cast<int64_t>(start.ns));
  y.Field("quiet", quiet);
}

DatasetSummary WriteDataset(const DatasetOptions& options, const fs::path& dir) {
  options.Validate();
  const auto t0 = std::chrono::steady_clock::now();
  ManualClock clock(options.start);
  SensorHeadOptions ho = options.head;
  ho.realtime = false;
  SensorHead head(ho, clock, options.start);
  Layout l = MakeLayout(dir, options.write_depth);
  WriteCommon(head, dir, l);
  if (options.write_ply) head.scene().WritePly(dir / "scene.ply", options.ply_spacing);
  const oculus::FireConfig cfg = FireConfigFor(ho.sonar);
  // PNGs are encoded on one background thread so rendering and compression overlap.
  ImageWriterPool png(1, {cv::IMWRITE_PNG_COMPRESSION, options.png_compression}, 8);
  Trajectory gt, sonar_poses;
  DatasetSummary sum;
  const Timestamp end = head.FrameTime(options.frames);
  ProgressBar bar(options.frames, "sim", options.quiet);
  uint64_t offset = 0;
  while (sum.frames < options.frames) {
    SensorSample s = head.Next();
    if (auto* f = std::get_if<StereoFrame>(&s)) {
      WriteFrame(*f, l, png, options.write_depth);
      gt.push_back(StampedPose::From(f->t.seconds(), f->world_from_left));
      ++sum.frames;
      bar.Update(sum.frames);
    } else {
      const SonarFrame& p = std::get<SonarFrame>(s);
      if (p.t >= end) continue;
      WritePing(p, cfg, l, &offset, &png);
      sonar_poses.push_back(StampedPose::From(p.t.seconds(), p.world_from_sonar));
      ++sum.pings;
    }
  }
  // Pings after the last frame but before its end (frames win ties in Next()).
  while (ho.sonar_rate > 0 && head.PingTime(sum.pings) < end) {
    const SonarFrame p = head.RenderPing(head.PingTime(sum.pings));
    WritePing(p, cfg, l, &offset, &png);
    sonar_poses.push_back(StampedPose::From(p.t.seconds(), p.world_from_sonar));
    ++sum.pings;
  }
  bar.Finish();
  png.Finish();
  CheckStreams(l, dir);
  WriteTumTrajectory(dir / "groundtruth.tum", gt);
  WriteTumTrajectory(dir / "sonar" / "poses.tum", sonar_poses);
  sum.ping_bytes = offset;
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  spdlog::info("sim: wrote {} frames and {} pings to {} in {:.2f} s", sum.frames, sum.pings, dir.string(), sum.seconds);
  return sum;
}

// ---------------------------------------------------------------------------------------------
void CalibTargetOptions::Validate() const {
  SERDP_CHECK_ARG(frames >= 1 && frames <= 10000, "frames must be in [1, 10000], got ", frames);
  SERDP_CHECK_ARG(board.cols >= 3 && board.rows >= 3 && board.square > 0.005, "board must have >= 3x3 inner corners");
  SERDP_CHECK_ARG(min_distance > 0.2 && max_distance > min_distance, "need 0.2 < min_distance < max_distance");
  SERDP_CHECK_ARG(sonar_gain_percent > 0 && sonar_gain_percent <= 100, "sonar_gain_percent must be in (0, 100]");
}

void CalibTargetOptions::Describe(YamlWriter& y) const {
  y.Begin("head");
  DescribeHead(y, head);
  y.End();
  y.Field("frames", frames);
  y.Begin("board").Field("cols", board.cols).Field("rows", board.rows).Field("square", board.square).End();
  y.Field("min_distance", min_distance);
  y.Field("sonar_gain_percent", sonar_gain_percent);
  y.Field("board_acoustic", board_acoustic);
  y.Field("start_ns", static_cast<int64_t>(start.ns));
  y.Field("quiet", quiet);
}

DatasetSummary WriteCalibTargetDataset(const CalibTargetOptions& options, const fs::path& dir) {
  options.Validate();
  const auto t0 = std::chrono::steady_clock::now();
  SensorHeadOptions ho = options.head;
  ho.sonar.gain_percent = options.sonar_gain_percent;
  // The head is fixed, looking horizontally along +X from the tank edge.
  SceneSpec scene;
  scene.name = "calib-target";
  ObjectSpec board;
  board.type = ObjectType::kChessboard;
  board.board = options.board;
  board.acoustic = options.board_acoustic;
  board.pose = PoseFromXyzYpr({0.3, 0.1, 0.4}, 0);
  scene.objects.push_back(board);
  ho.scene = scene;
  Eigen::Isometry3d head_pose = Eigen::Isometry3d::Identity();
  head_pose.linear() = LookRotation(Eigen::Vector3d(1, 0, -0.05));
  head_pose.translation() = Eigen::Vector3d(-0.7, 0.1 - ho.cameras.baseline / 2, 0.45);
  ho.trajectory = {StampedPose::From(0.0, head_pose)};
  ho.realtime = false;
  ManualClock clock(options.start);
  SensorHead head(ho, clock, options.start);
  Scene& sc = const_cast<Scene&>(head.scene());  // the head's scene; moved between renders only
  Layout l = MakeLayout(dir, false);
  WriteCommon(head, dir, l);
  const oculus::FireConfig cfg = FireConfigFor(ho.sonar);
  const StereoCalibration& calib = head.calibration();
  const SonarExtrinsic& ext = head.extrinsic();
  Eigen::Isometry3d left_from_sonar = Eigen::Isometry3d::Identity();
  left_from_sonar.linear() = ext.R.transpose();
  left_from_sonar.translation() = -ext.R.transpose() * ext.t;
  const Eigen::Isometry3d world_from_sonar = head_pose * left_from_sonar;
  std::mt19937_64 rng(ho.seed * 7919 + 17);
  std::uniform_real_distribution<double> u(0, 1);
  const ChessboardSpec& b = options.board;
  const double el_half = ho.sonar.ElevationApertureDeg() / 2 * kDeg;
  const double az_half = ho.sonar.ApertureDeg() / 2 * kDeg;
  auto visible = [&](const Eigen::Isometry3d& left_from_board) {
    for (int cam = 0; cam < 2; ++cam) {
      Eigen::Isometry3d cam_from_left = Eigen::Isometry3d::Identity();
      if (cam == 1) {
        cam_from_left.linear() = calib.R;
        cam_from_left.translation() = calib.T;
      }
      const CameraIntrinsics& k = cam == 0 ? calib.left : calib.right;
      for (int j = -1; j <= b.rows; j += b.rows + 1)
        for (int i = -1; i <= b.cols; i += b.cols + 1) {
          const Eigen::Vector3d pc = cam_from_left * left_from_board * Eigen::Vector3d(i * b.square, j * b.square, 0);
          if (pc.z() < 0.1) return false;
          const Eigen::Vector2d px = k.Project(pc);
          if (px.x() < 15 || px.y() < 15 || px.x() > k.width - 16 || px.y() > k.height - 16) return false;
        }
      // Facing the camera.
      const Eigen::Vector3d n = (cam_from_left * left_from_board).linear().col(2);
      if (n.z() < 0.35) return false;
    }
    return true;
  };
  Trajectory gt, board_world, board_left, sonar_poses;
  ImageWriterPool png(1, {cv::IMWRITE_PNG_COMPRESSION, 1}, 8);
  DatasetSummary sum;
  uint64_t offset = 0;
  std::ofstream reflector_csv = OpenOut(dir / "sonar" / "reflector.csv");
  reflector_csv << "#frame,timestamp [ns],range [m],bearing [rad],elevation [rad],x_sonar,y_sonar,z_sonar\n";
  for (int k = 0; k < options.frames; ++k) {
    Eigen::Isometry3d sonar_from_board;
    bool ok = false;
    // Informative poses (docs/calib.md): ranges, bearings and elevations stratified over the
    // field of view by low-discrepancy sequences, the reflector alternately in the upper and
    // lower part of the elevation aperture (a range depends on the sonar's vertical offset only
    // through sin(elevation)), and the board tilted about both axes in all four sign
    // combinations. Each attempt perturbs the design until both cameras see the whole board.
    const double fd = VanDerCorput(k + 1, 2), fb = VanDerCorput(k + 1, 3), fe = VanDerCorput(k + 1, 5);
    const double elev_sign = k % 2 == 0 ? 1.0 : -1.0;
    const int quadrant = (k / 2) % 4;
    const double sx = (quadrant & 1) ? 1.0 : -1.0, sy = (quadrant & 2) ? 1.0 : -1.0;
    for (int attempt = 0; attempt < 5000 && !ok; ++attempt) {
      const double relax = 1.0 - 0.8 * attempt / 5000.0;  // toward the beam centre if needed
      const double jit = attempt == 0 ? 0.0 : 1.0;
      // Near poses may not fit the view: later attempts also move the board farther away.
      const double fd_try = std::clamp(fd + jit * 0.15 * (2 * u(rng) - 1) + (1 - relax) * u(rng), 0.0, 1.0);
      const double d = options.min_distance + fd_try * (options.max_distance - options.min_distance);
      const double th = std::clamp((2 * fb - 1) + jit * 0.3 * (2 * u(rng) - 1), -1.0, 1.0) * 0.7 * az_half * relax;
      const double ph = elev_sign * std::clamp(0.6 + 0.35 * fe + jit * 0.1 * (2 * u(rng) - 1), 0.3, 0.95) * el_half *
                        (0.5 + 0.5 * relax);
      const Eigen::Vector3d origin = SonarPolarToCartesian({d, th, ph});
      // Board z (into the board) roughly along the sonar's z, tilted and rolled.
      const Eigen::Matrix3d base =
          (Eigen::AngleAxisd(sy * (12 + 23 * u(rng)) * kDeg * relax, Eigen::Vector3d::UnitY()) *
           Eigen::AngleAxisd(sx * (12 + 18 * u(rng)) * kDeg * relax, Eigen::Vector3d::UnitX()) *
           Eigen::AngleAxisd((2 * u(rng) - 1) * 25 * kDeg + (u(rng) < 0.5 ? 3.14159265358979323846 : 0.0),
                             Eigen::Vector3d::UnitZ()))
              .toRotationMatrix();
      sonar_from_board = Eigen::Isometry3d::Identity();
      sonar_from_board.linear() = base;
      sonar_from_board.translation() = origin;
      ok = visible(left_from_sonar * sonar_from_board);
    }
    if (!ok)
      throw Error(detail::Concat("calib-target: could not find a visible board pose for frame ", k,
                                 " (board too large for the view?)"));
    const Eigen::Isometry3d world_from_board = world_from_sonar * sonar_from_board;
    sc.SetObjectPose(0, world_from_board);
    const StereoFrame f = head.RenderStereo(k);
    WriteFrame(f, l, png, false);
    gt.push_back(StampedPose::From(f.t.seconds(), f.world_from_left));
    board_world.push_back(StampedPose::From(f.t.seconds(), world_from_board));
    board_left.push_back(StampedPose::From(f.t.seconds(), left_from_sonar * sonar_from_board));
    SonarFrame p = head.RenderPing(f.t);
    WritePing(p, cfg, l, &offset, &png);
    sonar_poses.push_back(StampedPose::From(p.t.seconds(), p.world_from_sonar));
    const SonarPolar pol = SonarCartesianToPolar(sonar_from_board.translation());
    const Eigen::Vector3d xs = sonar_from_board.translation();
    reflector_csv << k << "," << f.t.ns << "," << pol.range << "," << pol.bearing << "," << pol.elevation << ","
                  << xs.x() << "," << xs.y() << "," << xs.z() << "\n";
    ++sum.frames;
    ++sum.pings;
  }
  png.Finish();
  CheckStreams(l, dir);
  WriteTumTrajectory(dir / "groundtruth.tum", gt);
  WriteTumTrajectory(dir / "target_poses_world.tum", board_world);
  WriteTumTrajectory(dir / "target_poses_left.tum", board_left);
  WriteTumTrajectory(dir / "sonar" / "poses.tum", sonar_poses);
  {
    cv::FileStorage t((dir / "target.yaml").string(), cv::FileStorage::WRITE);
    if (!t.isOpened()) throw CantCreateError("cannot create " + (dir / "target.yaml").string());
    t << "type"
      << "chessboard";
    t << "inner_corners_cols" << b.cols << "inner_corners_rows" << b.rows << "square_size" << b.square;
    t << "margin" << b.margin;
    t << "reflector_board"
      << "[" << 0.0 << 0.0 << 0.0 << "]";
    t << "comment"
      << "board frame: origin at the first inner corner, x along cols, y along rows, z into the board; "
         "target_poses_left.tum holds left_camera_from_board per frame";
  }
  sum.ping_bytes = offset;
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sum;
}

// ---------------------------------------------------------------------------------------------
std::vector<BenchResult> RunBenchmark(const SensorHeadOptions& base, double seconds) {
  std::vector<BenchResult> out;
  auto cpu_now = [] {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
  };
  double cpu_per_item = 0;
  auto rate = [&](const std::function<void()>& fn) {
    fn();  // warm-up
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = cpu_now();
    int n = 0;
    double el = 0;
    do {
      fn();
      ++n;
      el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    } while (el < seconds || n < 3);
    cpu_per_item = (cpu_now() - c0) / n;
    return n / el;
  };
  ManualClock clock(Timestamp(0));
  for (const auto& [w, h] : {std::pair{640, 480}, std::pair{1280, 720}}) {
    SensorHeadOptions o = base;
    o.cameras.width = w;
    o.cameras.height = h;
    BenchResult r{"stereo frames", w, h, 0, 0};
    for (bool par : {true, false}) {
      o.parallel = par;
      SensorHead head(o, clock, Timestamp(0));
      int64_t k = 0;
      const double v = rate([&] { (void)head.RenderStereo(k++ % 300); });
      (par ? r.rate_parallel : r.rate_sequential) = v;
      if (par) r.cpu_per_item = cpu_per_item;
    }
    out.push_back(r);
  }
  for (int beams : {256, 512}) {
    SensorHeadOptions o = base;
    o.sonar.beams = beams;
    BenchResult r{"pings " + std::to_string(beams) + " beams " + std::to_string(o.sonar.NumRanges()) + " ranges", beams,
                  o.sonar.NumRanges(), 0, 0};
    for (bool par : {true, false}) {
      o.parallel = par;
      SensorHead head(o, clock, Timestamp(0));
      int64_t k = 0;
      const oculus::FireConfig cfg = FireConfigFor(o.sonar);
      const double v = rate([&] { (void)head.RenderPingMessage(Timestamp(k++ * 100'000'000), cfg); });
      (par ? r.rate_parallel : r.rate_sequential) = v;
      if (par) r.cpu_per_item = cpu_per_item;
    }
    out.push_back(r);
  }
  return out;
}

void RemoveDataset(const fs::path& dir) {
  static const char* const kEntries[] = {
      "mav0",        "sonar",           "calibration.yaml",       "sonar_extrinsic.yaml",  "scene.yaml",
      "scene.ply",   "groundtruth.tum", "target_poses_world.tum", "target_poses_left.tum", "target.yaml",
      "options.yaml"};
  for (const char* name : kEntries) {
    std::error_code ec;
    fs::remove_all(dir / name, ec);
    if (ec)
      throw CantCreateError("cannot remove " + (dir / name).string() + " of an earlier data set: " + ec.message());
  }
}

}  // namespace serdp::sim
