#include "calib/sim_dataset.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "calib/mov_sequence.h"
#include "core/error.h"
#include "oculus/ping.h"

namespace serdp::calib {

SonarImage SonarImageFromPing(const oculus::PingView& ping) {
  SonarImage s = oculus::ToSonarImage(ping);
  // Row i is the bin [i, i+1) * resolution; its centre (APL's oculus_sonar_driver convention).
  s.range_start = 0.5 * ping.range_resolution();
  return s;
}

TargetSpec ReadTargetYaml(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) throw IoError("target description not found: " + path.string());
  cv::FileStorage fs;
  try {
    fs.open(path.string(), cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw FormatError("cannot parse " + path.string() + ": " + e.what());
  }
  TargetSpec t;
  if (fs["inner_corners_cols"].empty() || fs["inner_corners_rows"].empty() || fs["square_size"].empty())
    throw FormatError(path.string() + ": expected inner_corners_cols, inner_corners_rows, square_size");
  t.board.cols = static_cast<int>(fs["inner_corners_cols"]);
  t.board.rows = static_cast<int>(fs["inner_corners_rows"]);
  t.board.square = static_cast<double>(fs["square_size"]);
  const cv::FileNode r = fs["reflector_board"];
  if (!r.empty()) {
    std::vector<double> v;
    r >> v;
    if (v.size() != 3) throw FormatError(path.string() + ": reflector_board must have 3 numbers");
    t.reflector_in_target = {v[0], v[1], v[2]};
  }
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
std::vector<std::vector<std::string>> ReadCsv(const std::filesystem::path& path, size_t min_cols) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open " + path.string());
  std::vector<std::vector<std::string>> rows;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cols;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cols.push_back(c);
    if (cols.size() < min_cols)
      throw FormatError(path.string() + ":" + std::to_string(lineno) + ": expected " + std::to_string(min_cols) +
                        " columns");
    rows.push_back(cols);
  }
  return rows;
}
int64_t ToInt(const std::string& s, const std::filesystem::path& p) {
  try {
    return std::stoll(s);
  } catch (const std::exception&) {
    throw FormatError(p.string() + ": not an integer: '" + s + "'");
  }
}
}  // namespace

SimDataset::SimDataset(const std::filesystem::path& dir) : dir_(dir) {
  const auto cams = dir / "mav0" / "cam0" / "data.csv";
  const auto pings = dir / "sonar" / "pings.csv";
  for (const auto& p : {cams, pings, dir / "sonar" / "pings.raw"})
    if (!std::filesystem::exists(p)) throw IoError("not a serdp_sim data set: missing " + p.string());
  for (const auto& r : ReadCsv(cams, 2)) {
    std::string f = r[1];
    f.erase(0, f.find_first_not_of(' '));
    frames_.push_back({ToInt(r[0], cams), f});
  }
  for (const auto& r : ReadCsv(pings, 4))
    pings_.push_back(
        {ToInt(r[1], pings), static_cast<uint64_t>(ToInt(r[2], pings)), static_cast<uint64_t>(ToInt(r[3], pings))});
  if (frames_.empty() || pings_.empty()) throw FormatError("data set " + dir.string() + " has no frames or no pings");
  std::sort(pings_.begin(), pings_.end(), [](const PingIndex& a, const PingIndex& b) { return a.t < b.t; });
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
  for (int i = 0; i < num_frames(); ++i) {
    const cv::Mat img = cv::imread(left_image(i).string(), cv::IMREAD_GRAYSCALE);
    if (img.empty()) throw IoError("cannot read image " + left_image(i).string());
    fn(i, img);
  }
}

cv::Mat SimDataset::LeftImage(int frame) const {
  SERDP_CHECK_ARG(frame >= 0 && frame < num_frames(), "frame ", frame, " out of range (data set ", dir_.string(),
                  " has ", num_frames(), " frames)");
  cv::Mat img = cv::imread(left_image(frame).string(), cv::IMREAD_COLOR);
  if (img.empty()) throw IoError("cannot read image " + left_image(frame).string());
  return img;
}

std::filesystem::path SimDataset::left_image(int i) const {
  return dir_ / "mav0" / "cam0" / "data" / frames_.at(static_cast<size_t>(i)).file;
}

SonarImage SimDataset::PingForFrame(int i) const {
  SERDP_CHECK_ARG(i >= 0 && i < num_frames(), "frame ", i, " out of range (data set ", dir_.string(), " has ",
                  num_frames(), " frames)");
  const int64_t t = frame_time(i);
  auto it = std::lower_bound(pings_.begin(), pings_.end(), t, [](const PingIndex& p, int64_t v) { return p.t < v; });
  if (it == pings_.end() || (it != pings_.begin() && std::llabs(std::prev(it)->t - t) < std::llabs(it->t - t))) --it;
  std::ifstream in(dir_ / "sonar" / "pings.raw", std::ios::binary);
  if (!in) throw IoError("cannot open " + (dir_ / "sonar" / "pings.raw").string());
  oculus::Bytes b(it->size);
  in.seekg(static_cast<std::streamoff>(it->offset));
  in.read(reinterpret_cast<char*>(b.data()), static_cast<std::streamsize>(b.size()));
  if (!in)
    throw FormatError("pings.raw: cannot read " + std::to_string(it->size) + " bytes at offset " +
                      std::to_string(it->offset));
  return SonarImageFromPing(oculus::PingView(oculus::MakeShared(std::move(b))));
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

std::unique_ptr<CalibSequence> OpenCalibSequence(const std::filesystem::path& input, const SequenceOptions& options) {
  options.Validate();
  if (!std::filesystem::exists(input)) throw IoError("input not found: " + input.string());
  if (std::filesystem::is_directory(input)) return std::make_unique<SimDataset>(input);
  std::string ext = input.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (std::filesystem::is_regular_file(input) && (ext == ".mov" || ext == ".mp4"))
    return std::make_unique<MovSequence>(input, options);
  throw InvalidArgument("input must be a serdp_sim data set directory or a .mov recording: " + input.string());
}

void SequenceOptions::Validate() const {
  SERDP_CHECK_ARG(max_pair_dt_ns > 0, "max_pair_dt_ns must be positive, got ", max_pair_dt_ns);
}

}  // namespace serdp::calib
