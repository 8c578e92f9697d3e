#include "calib/sim_dataset.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <variant>

#include "core/calibration_io.h"
#include "core/error.h"
#include "input/input.h"
#include "oculus/ping.h"

namespace serdp::calib {

SonarImage SonarImageFromPing(const oculus::PingView& ping) {
  SonarImage s = oculus::ToSonarImage(ping);
  // Row i is the bin [i, i+1) * resolution; its centre (APL's oculus_sonar_driver convention).
  s.range_start = 0.5 * ping.range_resolution();
  return s;
}

TargetSpec ReadTargetYaml(const std::filesystem::path& path) {
  const TargetDescription d = ReadTargetDescription(path);  // the file format lives in core
  TargetSpec t;
  t.board.cols = d.cols;
  t.board.rows = d.rows;
  t.board.square = d.square;
  t.reflector_in_target = d.reflector;
  try {
    t.board.Validate();
  } catch (const InvalidArgument& e) {
    throw FormatError(path.string() + ": " + e.what());
  }
  return t;
}

std::map<int, ManualDetection> ReadManualDetections(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open manual detections " + path.string());
  std::map<int, ManualDetection> out;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line[0] == '#') continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream is(line);
    int frame;
    double range, bearing_deg;
    if (!(is >> frame >> range >> bearing_deg) || range <= 0)
      throw FormatError(path.string() + ":" + std::to_string(lineno) +
                        ": expected 'frame,range_m,bearing_deg' with range > 0");
    out[frame] = {range, bearing_deg * M_PI / 180.0};
  }
  return out;
}

namespace {
// First pass: timestamps only, left camera, with the pings.
input::InputOptions ScanOptions() {
  input::InputOptions o;
  o.stereo = false;
  o.decode = false;
  return o;
}
}  // namespace

SimDataset::SimDataset(const std::filesystem::path& dir) : dir_(dir) {
  auto in = input::Open(dir, ScanOptions());
  if (in->kind() != "sim")
    throw IoError("not a serdp_sim data set: missing " + (in->files().root / "sonar" / "pings.csv").string());
  // Each frame takes the ping nearest in time (the later one on a tie). Frames come before
  // pings of the same time, so a frame's candidates are the last ping seen and the next one.
  std::shared_ptr<const oculus::Bytes> prev;
  int64_t prev_t = 0;
  std::vector<size_t> waiting;  // frames (slots) whose next ping has not come yet
  size_t pings = 0;
  while (auto s = in->Next()) {
    if (const auto* f = std::get_if<input::Frame>(&*s)) {
      const auto i = static_cast<size_t>(f->index);
      if (frames_.size() <= i) frames_.resize(i + 1);
      frames_[i].t = f->t.ns;
      waiting.push_back(i);
      continue;
    }
    const auto& p = std::get<input::Ping>(*s);
    ++pings;
    for (const size_t i : waiting) {
      const int64_t t = frames_[i].t;
      const bool take_prev = prev && std::llabs(prev_t - t) < std::llabs(p.t.ns - t);
      frames_[i].ping = take_prev ? prev : p.bytes;
    }
    waiting.clear();
    prev = p.bytes;
    prev_t = p.t.ns;
  }
  for (const size_t i : waiting) frames_[i].ping = prev;
  if (frames_.empty() || pings == 0) throw FormatError("data set " + dir.string() + " has no frames or no pings");
}

bool SimDataset::has_target() const { return std::filesystem::exists(dir_ / "target.yaml"); }

std::optional<TargetSpec> SimDataset::Target() const {
  if (!has_target()) return std::nullopt;
  return ReadTargetYaml(dir_ / "target.yaml");
}

std::vector<int> SimDataset::PairedFrames() const {
  std::vector<int> v(frames_.size());
  for (size_t i = 0; i < v.size(); ++i) v[i] = static_cast<int>(i);
  return v;
}

void SimDataset::ForEachPairedFrame(const std::function<void(int, const cv::Mat&)>& fn) const {
  auto in = input::Open(dir_, input::InputOptions::LeftImages(input::ImageMode::kGrey));
  while (auto s = in->Next())
    if (const auto* f = std::get_if<input::Frame>(&*s)) fn(static_cast<int>(f->index), f->left);
}

cv::Mat SimDataset::LeftImage(int frame) const {
  SERDP_CHECK_ARG(frame >= 0 && frame < num_frames(), "frame ", frame, " out of range (data set ", dir_.string(),
                  " has ", num_frames(), " frames)");
  auto in = input::Open(dir_, input::InputOptions::LeftImages(input::ImageMode::kBgr));
  in->Seek(Timestamp(frame_time(frame)));
  while (auto s = in->Next()) {
    const auto* f = std::get_if<input::Frame>(&*s);
    if (!f) continue;
    if (f->index == frame) return f->left;
    if (f->t.ns > frame_time(frame)) break;
  }
  throw FormatError(detail::Concat(dir_.string(), ": cannot read left frame ", frame));
}

SonarImage SimDataset::PingForFrame(int i) const {
  SERDP_CHECK_ARG(i >= 0 && i < num_frames(), "frame ", i, " out of range (data set ", dir_.string(), " has ",
                  num_frames(), " frames)");
  return SonarImageFromPing(oculus::PingView(frames_[static_cast<size_t>(i)].ping));
}

void DatasetObservationOptions::Validate() const {
  detect.Validate();
  SERDP_CHECK_ARG(frame_step >= 1, "frame_step must be >= 1, got ", frame_step);
}

void RedetectReflectors(const CalibSequence& data, const SonarExtrinsic& extrinsic,
                        const std::map<int, ManualDetection>& manual, double range_window_m, double bearing_window_rad,
                        std::vector<TargetObservation>* obs, SubCellMethod subcell) {
  for (auto& o : *obs) {
    if (manual.count(o.frame)) continue;
    const SonarPolar p = SonarCartesianToPolar(extrinsic.ToSonar(o.ReflectorInCamera()));
    ReflectorSearchOptions ro;
    ro.expected_range_m = p.range;
    ro.range_window_m = range_window_m;
    ro.expected_bearing_rad = p.bearing;
    ro.bearing_window_rad = bearing_window_rad;
    ro.min_contrast = 1.5;
    ro.subcell = subcell;
    if (const auto det = FindReflector(data.PingForFrame(o.frame), ro)) {
      o.range = det->range;
      o.bearing = det->bearing;
      spdlog::debug("frame {}: reflector re-detected at {:.4f} m {:.3f} deg (predicted {:.4f} m {:.3f} deg)", o.frame,
                    o.range, o.bearing * 180 / M_PI, p.range, p.bearing * 180 / M_PI);
    } else {
      o.range = 0;  // rejected by the calibration's gate ("no sonar range")
    }
  }
}

TargetObservation PoseFromCorners(const std::vector<cv::Point2f>& corners, const ChessboardSpec& board,
                                  const CameraIntrinsics& cam) {
  const auto obj = BoardObjectPoints(board);
  SERDP_CHECK_ARG(corners.size() == obj.size(), "PoseFromCorners: ", corners.size(), " corners for a ", board.cols, "x",
                  board.rows, " board");
  cv::Mat k, d(1, 5, CV_64F), rvec, tvec;
  cv::eigen2cv(cam.K(), k);
  for (int i = 0; i < 5; ++i) d.at<double>(i) = cam.dist[static_cast<size_t>(i)];
  cv::solvePnP(obj, corners, k, d, rvec, tvec);
  std::vector<cv::Point2f> back;
  cv::projectPoints(obj, rvec, tvec, k, d, back);
  double se = 0;
  for (size_t i = 0; i < corners.size(); ++i) se += std::pow(cv::norm(corners[i] - back[i]), 2);
  TargetObservation o;
  cv::Mat rm;
  cv::Rodrigues(rvec, rm);
  cv::cv2eigen(rm, o.R_cam_target);
  cv::cv2eigen(tvec.reshape(1, 3), o.t_cam_target);
  o.pnp_rms_px = std::sqrt(se / static_cast<double>(corners.size()));
  return o;
}

std::vector<TargetObservation> ObservationsFromDataset(const CalibSequence& data, const CameraIntrinsics& left,
                                                       const TargetSpec& target,
                                                       const std::map<int, ManualDetection>& manual,
                                                       const DatasetObservationOptions& options) {
  options.Validate();
  std::vector<TargetObservation> out;
  int visited = 0;
  data.ForEachPairedFrame([&](int i, const cv::Mat& img) {
    if (visited++ % options.frame_step != 0) return;
    std::vector<cv::Point2f> corners;
    if (!DetectChessboard(img, target.board, &corners, options.detect)) {
      spdlog::info("frame {}: board not found", i);
      return;
    }
    TargetObservation o = PoseFromCorners(corners, target.board, left);
    o.frame = i;
    o.reflector_in_target = target.reflector_in_target;
    if (const auto m = manual.find(i); m != manual.end()) {
      o.range = m->second.range;
      o.bearing = m->second.bearing;
    } else {
      ReflectorSearchOptions ro = options.reflector;
      // The sonar sits within a few decimetres of the camera: look near the board's distance.
      ro.expected_range_m = o.ReflectorInCamera().norm();
      const auto det = FindReflector(data.PingForFrame(i), ro);
      if (!det) {
        spdlog::info("frame {}: no reflector near {:.2f} m in the sonar", i, ro.expected_range_m);
        return;
      }
      o.range = det->range;
      o.bearing = det->bearing;
      spdlog::debug("frame {}: reflector at {:.4f} m {:.3f} deg (peak {:.0f}, {} cells)", i, o.range,
                    o.bearing * 180 / M_PI, det->peak, det->pixels);
    }
    out.push_back(o);
  });
  return out;
}

}  // namespace serdp::calib
