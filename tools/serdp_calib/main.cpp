// serdp_calib: stereo calibration, camera-to-sonar extrinsic, sonar-into-camera projection.
// Thin: parse, call serdp::calib, print results on stdout. Contracts in docs/calib.md.
#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <vector>

#include "calib/camera_sonar.h"
#include "calib/mov_sequence.h"
#include "calib/projection.h"
#include "calib/sim_dataset.h"
#include "calib/stereo.h"
#include "common/run_tool.h"
#include "common/topic_flags.h"
#include "core/error.h"
#include "core/exit_codes.h"
#include "core/logging.h"
#include "core/output.h"
#include "core/yaml.h"

namespace fs = std::filesystem;
using namespace serdp;

namespace {

constexpr double kDeg = M_PI / 180.0;

struct Args {
  int verbosity = 0;
  bool quiet = false, force = false;
  // stereo
  std::string left, right, board = "", out;
  double square = 0;
  std::string ros_dir;
  bool drop_outliers = false;
  // sonar / project
  std::string input, calib, manual, extrinsic;
  bool linear_only = false;
  double aperture_deg = 12, sigma_range = 0.002, sigma_bearing_deg = 0.1, max_pnp = 1.0, max_transfer = 0.25;
  double elevation_sigma_deg = 0;
  int redetect = 2;
  double max_pair_dt_ms = 20;
  input::RosTopics topics;
  std::string subcell = "centroid";
  int frame = 0;
  double threshold = 128, min_range = 0, max_range = 1e9;
};

calib::TargetSpec TargetFor(const Args& a, const calib::CalibSequence& data) {
  const std::optional<calib::TargetSpec> stored = data.Target();
  if (!a.board.empty()) {
    if (a.square <= 0) throw InvalidArgument("--board needs --square (metres)");
    calib::TargetSpec t;
    t.board = calib::ParseBoardSize(a.board, a.square);
    if (stored) t.reflector_in_target = stored->reflector_in_target;
    return t;
  }
  if (stored) return *stored;
  throw FormatError("no target: give --board and --square (a .mov carries no target.yaml)");
}

std::unique_ptr<calib::CalibSequence> Open(const Args& a) {
  if (!(a.max_pair_dt_ms > 0)) throw InvalidArgument("--max-pair-dt must be positive (ms)");
  calib::SequenceOptions so;
  so.max_pair_dt_ns = static_cast<int64_t>(a.max_pair_dt_ms * 1e6);
  so.topics = a.topics;
  auto seq = calib::OpenCalibSequence(a.input, so);
  if (const auto* mov = dynamic_cast<const calib::MovSequence*>(seq.get())) {
    const auto& p = mov->pairing();
    std::printf(
        "pairing: %lld left frames, %lld pings -> %lld pairs within %.1f ms (worst %.2f ms); rejected pings: %lld "
        "too far from a frame, %lld superseded by a nearer ping, %lld not ping results\n",
        static_cast<long long>(p.left_frames), static_cast<long long>(p.pings), static_cast<long long>(p.pairs),
        a.max_pair_dt_ms, p.worst_pair_dt_ns * 1e-6, static_cast<long long>(p.too_far),
        static_cast<long long>(p.superseded), static_cast<long long>(p.unparsable));
  }
  return seq;
}

int RunStereo(const Args& a) {
  calib::StereoCalibOptions o;
  if (a.square <= 0) throw InvalidArgument("--square must be positive (metres)");
  o.board = calib::ParseBoardSize(a.board, a.square);
  o.drop_outliers = a.drop_outliers;
  const auto res = calib::CalibrateStereo(calib::ExpandGlob(a.left), calib::ExpandGlob(a.right), o);
  WriteStereoCalibration(a.out, res.calib);
  YamlWriter().Field("left", a.left).Field("right", a.right).Section("stereo", o).Save(OptionsPathBeside(a.out));
  if (!a.ros_dir.empty()) calib::WriteRosStereoCameraInfo(a.ros_dir, res.calib);
  std::printf("RMS reprojection error: left %.4f px, right %.4f px, stereo %.4f px (%d views)\n", res.left_rms_px,
              res.right_rms_px, res.stereo_rms_px, res.used_views);
  std::printf("%-4s %-40s %9s %9s %9s %s\n", "view", "left image", "left px", "right px", "stereo px", "status");
  for (size_t i = 0; i < res.views.size(); ++i) {
    const auto& v = res.views[i];
    const char* status = !v.detected ? "no board" : v.outlier ? (v.used ? "OUTLIER" : "OUTLIER dropped") : "ok";
    std::printf("%-4zu %-40s %9.4f %9.4f %9.4f %s\n", i, fs::path(v.left_path).filename().string().c_str(),
                v.left_rms_px, v.right_rms_px, v.stereo_rms_px, status);
  }
  const auto& l = res.calib.left;
  std::printf("left  fx %.3f fy %.3f cx %.3f cy %.3f\n", l.fx, l.fy, l.cx, l.cy);
  std::printf("right fx %.3f fy %.3f cx %.3f cy %.3f\n", res.calib.right.fx, res.calib.right.fy, res.calib.right.cx,
              res.calib.right.cy);
  std::printf("baseline %.5f m, T [%.5f %.5f %.5f]\n", res.calib.Baseline(), res.calib.T.x(), res.calib.T.y(),
              res.calib.T.z());
  std::printf("wrote %s\n", a.out.c_str());
  return exit_code::kOk;
}

int RunSonar(const Args& a) {
  const StereoCalibration stereo = ReadStereoCalibration(a.calib);
  const auto seq = Open(a);
  const calib::CalibSequence& data = *seq;
  const calib::TargetSpec target = TargetFor(a, data);
  std::map<int, calib::ManualDetection> manual;
  if (!a.manual.empty()) manual = calib::ReadManualDetections(a.manual);
  calib::DatasetObservationOptions dopt;
  dopt.reflector.subcell = a.subcell == "peak" ? calib::SubCellMethod::kGaussianPeak : calib::SubCellMethod::kCentroid;
  auto obs = calib::ObservationsFromDataset(data, stereo.left, target, manual, dopt);
  spdlog::info("{} observations from {} frames", obs.size(), data.num_frames());
  calib::CameraSonarOptions o;
  o.elevation_aperture_rad = a.aperture_deg * kDeg;
  o.sigma_range_m = a.sigma_range;
  o.sigma_bearing_rad = a.sigma_bearing_deg * kDeg;
  o.elevation_sigma_rad = a.elevation_sigma_deg * kDeg;
  o.max_pnp_rms_px = a.max_pnp;
  o.max_transfer_error_m = a.max_transfer;
  o.refine = !a.linear_only;
  auto res = calib::CalibrateCameraSonar(obs, o);
  // Second pass: look for the reflector where the first estimate predicts it.
  for (int pass = 0; pass < a.redetect; ++pass) {
    calib::RedetectReflectors(data, res.refined, manual, 0.05, 3 * kDeg, &obs, dopt.reflector.subcell);
    res = calib::CalibrateCameraSonar(obs, o);
  }
  const SonarExtrinsic& e = res.refined;
  WriteSonarExtrinsic(a.out, e);
  YamlWriter y;  // the options it ran with, beside the output
  y.Field("input", a.input).Field("calib", a.calib).Field("manual", a.manual).Field("redetect", a.redetect);
  y.Section("reflector", dopt.reflector).Section("camera_sonar", o).Save(OptionsPathBeside(a.out));
  std::printf("extrinsic (%s): X_sonar = R X_leftcam + t\n", a.linear_only ? "linear" : "refined");
  for (int r = 0; r < 3; ++r) std::printf("R [% .6f % .6f % .6f]\n", e.R(r, 0), e.R(r, 1), e.R(r, 2));
  std::printf("t [% .5f % .5f % .5f] m\n", e.t.x(), e.t.y(), e.t.z());
  const Eigen::Vector3d c = e.ToCamera(Eigen::Vector3d::Zero());
  std::printf("sonar origin in left camera [% .5f % .5f % .5f] m\n", c.x(), c.y(), c.z());
  if (!a.linear_only) {
    const Eigen::Vector3d st = res.TranslationSigmaM() * 1e3, sr = res.RotationSigmaRad() / kDeg;
    std::printf("uncertainty (1 sigma): t [%.2f %.2f %.2f] mm, rotation [%.3f %.3f %.3f] deg\n", st.x(), st.y(), st.z(),
                sr.x(), sr.y(), sr.z());
    std::printf("linear solution differs by %.2f mm, %.3f deg\n", (res.linear.t - e.t).norm() * 1e3,
                calib::RotationAngle(res.linear.R, e.R) / kDeg);
  }
  std::printf("accepted observations: %d of %d (RMS range %.2f mm, bearing %.3f deg)\n", res.num_accepted,
              res.num_input, res.rms_range_m * 1e3, res.rms_bearing_rad / kDeg);
  for (const auto& r : res.observations)
    if (!r.accepted) std::printf("rejected frame %d: %s\n", r.frame, r.reason.c_str());
  std::printf("wrote %s\n", a.out.c_str());
  return exit_code::kOk;
}

int RunProject(const Args& a) {
  const StereoCalibration stereo = ReadStereoCalibration(a.calib);
  const SonarExtrinsic e = ReadSonarExtrinsic(a.extrinsic);
  const auto seq = Open(a);
  const calib::CalibSequence& data = *seq;
  if (a.frame < 0 || a.frame >= data.num_frames())
    throw InvalidArgument(
        detail::Concat("--frame ", a.frame, " out of range (input has ", data.num_frames(), " frames)"));
  cv::Mat img = data.LeftImage(a.frame);
  calib::ProjectionOptions po;
  po.threshold = a.threshold;
  po.min_range_m = a.min_range;
  po.max_range_m = a.max_range;
  po.elevation_aperture_rad = a.aperture_deg * kDeg;
  const calib::SonarImage ping = data.PingForFrame(a.frame);
  const auto returns = calib::ProjectSonarReturns(ping, stereo.left, e, po);
  // The reflector: near the board's distance when the target is known, else the strongest blob.
  calib::ReflectorSearchOptions ro;
  if (a.min_range > 0) ro.min_range_m = a.min_range;
  if (data.Target() || !a.board.empty()) {
    const calib::TargetSpec target = TargetFor(a, data);
    std::vector<cv::Point2f> corners;
    if (calib::DetectChessboard(img, target.board, &corners)) {
      calib::TargetObservation o = calib::PoseFromCorners(corners, target.board, stereo.left);
      o.reflector_in_target = target.reflector_in_target;
      ro.expected_range_m = o.ReflectorInCamera().norm();
    }
  }
  calib::DrawProjection(&img, returns);
  if (!cv::imwrite(a.out, img)) throw CantCreateError("cannot write " + a.out);
  YamlWriter()
      .Field("input", a.input)
      .Field("frame", a.frame)
      .Section("projection", po)
      .Section("reflector", ro)
      .Save(OptionsPathBeside(a.out));
  std::printf("projected %zu sonar cells of frame %d into %s\n", returns.size(), a.frame, a.out.c_str());
  if (const auto det = calib::FindReflector(ping, ro)) {
    if (const auto px = calib::ProjectSonarPoint({det->range, det->bearing, 0.0}, stereo.left, e))
      std::printf("reflector: range %.4f m, bearing %.3f deg -> centre-line pixel (%.2f, %.2f)\n", det->range,
                  det->bearing / kDeg, px->x(), px->y());
  }
  return exit_code::kOk;
}

int Run(int argc, char** argv) {
  CLI::App app{"serdp_calib: stereo calibration, camera-to-sonar extrinsic and sonar projection"};
  app.require_subcommand(1);
  app.footer(
      "Exit codes: 0 ok, 2 usage/invalid options, 65 malformed input or degenerate data, 66 missing input, "
      "73 cannot write output (or it exists, without --force), 74 write error, 1 other.");
  Args a;
  app.add_flag("-v,--verbose", a.verbosity, "more logging (stderr)");
  app.add_flag("-q,--quiet", a.quiet, "warnings only");
  app.add_flag("--force", a.force, "replace an existing -o file (never an input)");

  auto* st = app.add_subcommand("stereo", "stereo calibration from chessboard image pairs");
  st->add_option("--left", a.left, "glob of left images, e.g. 'DIR/left*.jpg' (quote it)")->required();
  st->add_option("--right", a.right, "glob of right images (paired with --left in sorted order)")->required();
  st->add_option("--board", a.board, "inner corners COLSxROWS, e.g. 9x6")->required();
  st->add_option("--square", a.square, "square size <m>")->required();
  st->add_option("-o,--output", a.out, "OpenCV stereo YAML to write")->required();
  st->add_option("--ros-dir", a.ros_dir, "also write ROS camera_info left.yaml/right.yaml here");
  st->add_flag("--drop-outliers", a.drop_outliers, "recalibrate without the outlier views");

  auto* so = app.add_subcommand("sonar", "camera-to-sonar extrinsic from a target sequence");
  so->add_option("input", a.input, "serdp_sim data set directory, serdp_recorder .mov, .mcap or ROS 1 .bag")
      ->required();
  so->add_option("--calib", a.calib, "stereo calibration YAML (left intrinsics used)")->required();
  so->add_option("--board", a.board, "inner corners COLSxROWS (default: the input's target.yaml)");
  so->add_option("--square", a.square, "square size <m> (with --board)");
  so->add_option("-o,--output", a.out, "sonar extrinsic YAML to write (R, t: X_sonar = R X_leftcam + t)")->required();
  so->add_option("--manual", a.manual, "CSV 'frame,range_m,bearing_deg' overriding the reflector detection");
  so->add_flag("--linear-only", a.linear_only, "skip the nonlinear refinement");
  so->add_option("--aperture", a.aperture_deg, "vertical aperture <deg>")->capture_default_str();
  so->add_option("--sigma-range", a.sigma_range, "range noise <m>")->capture_default_str();
  so->add_option("--sigma-bearing", a.sigma_bearing_deg, "bearing noise <deg>")->capture_default_str();
  so->add_option("--elevation-sigma", a.elevation_sigma_deg,
                 "poses taken at the beam-pattern peak: elevation spread <deg> (0 = free within aperture)")
      ->capture_default_str();
  so->add_option("--redetect", a.redetect, "passes re-detecting the reflector where the estimate predicts it")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  so->add_option("--max-pnp-rms", a.max_pnp, "camera gate: board reprojection RMS <px>")->capture_default_str();
  so->add_option("--max-transfer", a.max_transfer, "report's gate: transfer error <m>")->capture_default_str();
  so->add_option("--max-pair-dt", a.max_pair_dt_ms, ".mov: max ping-to-left-frame time difference <ms>")
      ->capture_default_str();
  so->add_option("--subcell", a.subcell, "reflector position within the cells: centroid | peak (Gaussian fit)")
      ->capture_default_str()
      ->check(CLI::IsMember({"centroid", "peak"}));

  auto* pr = app.add_subcommand("project", "draw sonar returns of one frame into the left image");
  pr->add_option("input", a.input, "serdp_sim data set directory, serdp_recorder .mov, .mcap or ROS 1 .bag")
      ->required();
  pr->add_option("--calib", a.calib, "stereo calibration YAML")->required();
  pr->add_option("--extrinsic", a.extrinsic, "sonar extrinsic YAML")->required();
  pr->add_option("--frame", a.frame, "frame index (left video frame of a .mov)")->required();
  pr->add_option("--board", a.board, "inner corners COLSxROWS to locate the reflector (default: target.yaml)");
  pr->add_option("--square", a.square, "square size <m> (with --board)");
  pr->add_option("-o,--output", a.out, "PNG to write")->required();
  pr->add_option("--threshold", a.threshold, "intensity threshold (sample units)")->capture_default_str();
  pr->add_option("--min-range", a.min_range, "<m>")->capture_default_str();
  pr->add_option("--max-range", a.max_range, "<m> (e.g. 0.9 as in the report's Fig. 4.3)");
  pr->add_option("--aperture", a.aperture_deg, "vertical aperture <deg> for the bounds")->capture_default_str();
  pr->add_option("--max-pair-dt", a.max_pair_dt_ms, ".mov: max ping-to-left-frame time difference <ms>")
      ->capture_default_str();

  for (auto* sub : {so, pr}) tools::AddTopicFlags(*sub, a.topics);
  for (auto* sub : {st, so, pr}) sub->fallthrough();
  tools::Parse(app, argc, argv);
  InitLogging({a.quiet ? -1 : a.verbosity});
  // Checked before the work: an existing output (or one of the inputs) is never replaced silently.
  const std::vector<fs::path> inputs{a.input, a.calib, a.extrinsic, a.manual};
  CheckOutput(a.out, OutputKind::kFile, a.force, inputs, "-o");
  CheckOutput(OptionsPathBeside(a.out), OutputKind::kFile, a.force, inputs, "the options file of -o");
  if (*st && !a.ros_dir.empty())
    for (const char* f : {"left.yaml", "right.yaml"})
      CheckOutput(fs::path(a.ros_dir) / f, OutputKind::kFile, a.force, inputs, "--ros-dir");
  if (*st) return RunStereo(a);
  if (*so) return RunSonar(a);
  return RunProject(a);  // require_subcommand(1): one of the three was parsed
}

}  // namespace

int main(int argc, char** argv) { return serdp::tools::RunTool("serdp_calib", argc, argv, Run); }
