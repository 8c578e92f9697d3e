// lsd_slam_cli: metric stereo (or mono) LSD-SLAM on a recording (docs/stereo.md).
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>

#include "common/run_tool.h"
#include "common/signals.h"
#include "common/topic_flags.h"
#include "core/calibration_io.h"
#include "core/error.h"
#include "core/exit_codes.h"
#include "core/json.h"
#include "core/logging.h"
#include "core/output.h"
#include "core/progress.h"
#include "core/thread_priority.h"
#include "core/trajectory.h"
#include "core/yaml.h"
#include "eval/report.h"
#include "fusion/pipeline.h"
#include "input/stereo_feed.h"
#include "lsdslam/options.h"
#include "lsdslam/point_cloud.h"
#include "lsdslam/stereo/stereo_slam.h"
#include "ros/export/results.h"
#include "station/slam_view.h"

namespace {

namespace fs = std::filesystem;
using namespace serdp;
using namespace serdp::lsdslam::stereo;
using Clock = std::chrono::steady_clock;

struct Args {
  std::string input, calib, out = "lsd_slam_out", gt, config, left, right, mcap, ui, ui_token, depth_matcher = "dense",
                            sonar_extrinsic;
  input::RosTopics topics;
  bool mono = false, mono_stereo_init = false, realtime = false, quiet = false, sequential = false, force = false,
       no_sonar_check = false;
  int verbosity = 0, max_frames = 0, stereo_every = 1, max_disp = 0, init_frames = 150, tracking_max_width = 0;
  std::string mono_init = "two-view";
  double fps = 30, sigma_d = 0.5, illumination_sigma = 4.0, min_depth = 0.25;
  int rt_priority = 0;
};

int Run(int argc, char** argv) {
  CLI::App app{
      "lsd_slam_cli: metric stereo LSD-SLAM on a .mov, an .mcap, a ROS 1 .bag, an EuRoC mav0 folder or two image "
      "folders"};
  app.footer(
      "Outputs in -o DIR: trajectory.tum, keyframes.tum, cloud.ply, stats.json, options.yaml, stereo_options.yaml.\n"
      "Exit codes: 0 ok, 2 usage, 65 bad calibration/config/data, 66 input missing, 73 output not writable or not\n"
      "empty (without --force), 74 write error, 130 stopped by SIGINT/SIGTERM (outputs written up to there), 1 other.");
  Args a;
  app.add_option("INPUT", a.input, ".mov / .mcap / .bag recording or EuRoC mav0 folder (or use --left/--right)");
  app.add_option("--left", a.left, "folder of left images (with --right)");
  app.add_option("--right", a.right, "folder of right images (with --left)");
  app.add_option("--calib", a.calib,
                 "stereo calibration: OpenCV stereo YAML, EuRoC mav0 folder, or LEFT.yaml,RIGHT.yaml (ROS); "
                 "default: the one embedded in / beside the input");
  app.add_flag("--mono", a.mono, "monocular LSD-SLAM on the left camera (scale arbitrary)");
  app.add_flag("--mono-stereo-init", a.mono_stereo_init, "with --mono: first keyframe from the first pair's stereo");
  app.add_option("--mono-init", a.mono_init, "with --mono: first keyframe's depth (docs/lsdslam.md)")
      ->check(CLI::IsMember({"random", "two-view", "bootstrap"}))
      ->capture_default_str();
  app.add_option("--mono-init-frames", a.init_frames, "frames --mono-init may buffer")->capture_default_str();
  app.add_option("-o,--output", a.out, "output folder")->capture_default_str();
  app.add_flag("--force", a.force, "write into a non-empty output folder (replacing its files)");
  app.add_flag("--realtime", a.realtime, "pace input at its timestamps, skip stale frames (counted)");
  app.add_option("--rt-priority", a.rt_priority,
                 "real-time priority (1-99) of the tracking and reading threads; needs CAP_SYS_NICE or RLIMIT_RTPRIO")
      ->check(CLI::Range(0, 99));
  app.add_option("--gt", a.gt, "ground-truth trajectory (TUM, EuRoC CSV, KITTI) to evaluate against");
  app.add_option("--config", a.config, "lsdslam options YAML (keys of options.yaml; missing keys = defaults)");
  app.add_option("--fps", a.fps, "frame rate for image folders without ns file names")->capture_default_str();
  app.add_option("--max-frames", a.max_frames, "stop after N pairs (0 = all)")->check(CLI::NonNegativeNumber);
  app.add_option("--stereo-every", a.stereo_every, "static stereo on every N-th tracked frame (0 = keyframes only)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--tracking-max-width", a.tracking_max_width, "track levels < 2x this wide only [px], 0 = all")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--min-depth", a.min_depth, "closest scene depth [m]: sets the disparity search range")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-disp", a.max_disp, "disparity search range [px] (0 = from --min-depth)")
      ->check(CLI::Range(0, 0) | CLI::Range(8, 1024))
      ->capture_default_str();
  app.add_option("--depth-matcher", a.depth_matcher,
                 "stereo depth the map fuses: dense (SGM, the default) or semi (gradient pixels only)")
      ->check(CLI::IsMember({"dense", "semi"}))
      ->capture_default_str();
  app.add_option("--sigma-d", a.sigma_d, "disparity noise of a confident match [px]")->capture_default_str();
  app.add_option("--illumination-sigma", a.illumination_sigma,
                 "tracking image = image / blur(sigma px per 320 px width) against head-light shading; 0 = off")
      ->capture_default_str();
  app.add_flag("--sequential", a.sequential, "deterministic single-thread mode (not with --realtime)");
  app.add_flag("--no-sonar-check", a.no_sonar_check, "skip the scale check against the input's sonar (docs/stereo.md)");
  app.add_option("--sonar-extrinsic", a.sonar_extrinsic, "camera-to-sonar extrinsic (default: beside / in the input)");
  tools::AddTopicFlags(app, a.topics);
  app.add_option("--export-mcap", a.mcap, "also write /slam/pose, /slam/path, /slam/cloud as MCAP (docs/ros.md)");
  auto* ui = app.add_option("--ui", a.ui, "[ADDR:]PORT: the live 3D view in a browser (docs/station.md)");
  app.add_option("--ui-token", a.ui_token, "token the page must present (default: random off loopback)")->needs(ui);
  app.add_flag("-q,--quiet", a.quiet, "no progress bar, warnings only");
  app.add_flag("-v,--verbose", a.verbosity, "more logging (-vv trace)");
  tools::Parse(app, argc, argv);
  InitLogging(LogOptions{a.quiet ? -1 : a.verbosity});
  const tools::SignalStop signals;  // before any thread starts
  const bool folders = !a.left.empty() || !a.right.empty();
  if (folders && (a.left.empty() || a.right.empty())) throw InvalidArgument("--left and --right go together");
  if (folders == !a.input.empty()) throw InvalidArgument("give INPUT or --left DIR --right DIR (one of them)");
  if (a.mono_stereo_init && !a.mono) throw InvalidArgument("--mono-stereo-init goes with --mono");
  if (a.realtime && a.sequential) throw InvalidArgument("--realtime needs the threaded mode (drop --sequential)");
  // NaN / inf are refused by tools::Parse; --gt is checked before the run, not after it.
  if (a.fps <= 0 || a.sigma_d <= 0 || a.illumination_sigma < 0)
    throw InvalidArgument("--fps and --sigma-d must be > 0, --illumination-sigma >= 0");
  if (!a.gt.empty() && !fs::is_regular_file(a.gt)) throw serdp::NoInputError("ground truth not found: " + a.gt);
  if (!a.sonar_extrinsic.empty() && !fs::is_regular_file(a.sonar_extrinsic))
    throw serdp::NoInputError("sonar extrinsic not found: " + a.sonar_extrinsic);

  // --- input and calibration
  std::unique_ptr<input::StereoSource> source =
      folders ? input::OpenFolderPairSource(a.left, a.right, a.fps) : input::OpenStereoSource(a.input, a.topics);
  StereoCalibration calib;
  if (!a.calib.empty()) {
    calib = LoadStereoCalibration(a.calib);
  } else if (auto c = source->Calibration()) {
    calib = *c;
  } else {
    throw InvalidArgument(source->Describe() + " carries no calibration: give --calib FILE");
  }

  // After the inputs opened (a missing one is reported as such), before any work.
  CheckOutput(a.out, OutputKind::kFolder, a.force,
              {a.input, a.left, a.right, a.calib, a.gt, a.config, a.sonar_extrinsic});
  StereoSlamOptions so;
  if (!a.config.empty()) {
    if (!fs::exists(a.config)) throw serdp::NoInputError("config not found: " + a.config);
    so.slam = lsdslam::LoadOptions(a.config);
  }
  so.mono = a.mono;
  so.mono_stereo_init = a.mono_stereo_init;
  using MonoInit = StereoSlamOptions::MonoInit;
  so.mono_init = a.mono_init == "two-view"    ? MonoInit::kTwoView
                 : a.mono_init == "bootstrap" ? MonoInit::kBootstrap
                                              : MonoInit::kRandom;
  so.mono_init_max_frames = a.init_frames;
  so.stereo_every_n_frames = a.stereo_every;
  so.tracking_max_width_px = a.tracking_max_width;
  so.sigma_d_px = a.sigma_d;
  so.illumination_sigma_px = a.illumination_sigma;
  so.matcher.max_disparity = a.max_disp;
  so.min_depth_m = a.min_depth;
  so.dense_matcher = a.depth_matcher == "dense";
  if (a.sequential) so.slam.threaded = false;
  if (a.realtime) so.slam.threaded = true;
  if (a.realtime) so.slam.block_until_mapped = false;  // track every frame, map the newest
  std::error_code ec;
  fs::create_directories(a.out, ec);
  if (ec || !fs::is_directory(a.out)) throw serdp::CantCreateError("cannot create output folder " + a.out);
  const fs::path out(a.out);
  StereoSlam slam(calib, so);
  // Before the reader's thread starts (it inherits the class): tracking and decoding then run
  // first whatever else loads the machine. The SLAM's workers leave the class as they start.
  if (a.rt_priority > 0 && !SetThreadRealtime(a.rt_priority))
    std::fprintf(stderr, "lsd_slam_cli: warning: --rt-priority %d not allowed (needs CAP_SYS_NICE or RLIMIT_RTPRIO)\n",
                 a.rt_priority);
  const int rt_priority = ThreadRealtimePriority();
  lsdslam::SaveOptions(out / "options.yaml", slam.options().slam);
  YamlWriter stereo_yaml;  // rectifier, matcher and the stereo depth options
  stereo_yaml.Field("input", source->Describe()).Field("calib", a.calib).Field("realtime", a.realtime);
  slam.options().Describe(stereo_yaml);
  stereo_yaml.Save(out / "stereo_options.yaml");

  // --- run
  const int64_t total = a.max_frames > 0 && source->size() > 0 ? std::min<int64_t>(a.max_frames, source->size())
                                                               : (a.max_frames > 0 ? a.max_frames : source->size());
  ProgressBar bar(total > 0 ? total : 0, "lsd_slam", a.quiet);
  // The page: after the outputs are checked, before the run (its address is on stderr).
  const auto view = station::StartSlamView(a.ui, a.ui_token, a.input.empty() ? a.left : a.input);
  if (view) std::fprintf(stderr, "lsd_slam_cli: station: open %s\n", view->url().c_str());
  station::SlamProgress sp{0, total, 0, 0, 0};
  // Pairs read ahead; in real time paced, stale ones skipped undecoded (input/stereo_feed.h).
  input::StereoFeed feed(*source, {a.realtime, a.max_frames});
  const input::StereoFeedCounts& n = feed.counts();
  const auto wall0 = Clock::now();
  while (auto f = feed.Next(signals.token(), [&] {
    slam.NoteSkippedFrames(1);  // the health's frame-gap rule judges the next pose
    bar.Update(n.read);
  })) {
    slam.ProcessFrame(f->timestamp, f->left, f->right);
    bar.Update(n.read);
    sp = {n.read, total, n.taken, n.skipped, f->timestamp - n.first_t};
    if (view) view->Update(slam, sp);
  }
  bool interrupted = signals.interrupted();
  feed.Stop();  // the source's counts below
  slam.Finish();
  if (view) view->Finish(slam, {n.read, total, n.taken, n.skipped, sp.t});
  bar.Finish();
  const double wall_s = std::chrono::duration<double>(Clock::now() - wall0).count();
  const auto ds = feed.decode_stats();
  const int64_t read = n.read, processed = n.taken, dropped = n.skipped;
  const int64_t bad = source->bad_frames();  // skipped, counted; the run fails when they are the majority
  if (bad > processed && !interrupted)
    throw InvalidData(source->Describe() + ": " + std::to_string(bad) + " of " + std::to_string(bad + read) +
                      " frames could not be read (only " + std::to_string(processed) + " left; half must be readable)");
  if (processed == 0 && !interrupted) throw FormatError(source->Describe() + ": no frames");

  // --- outputs
  const Trajectory traj = slam.GetTrajectory();
  const Trajectory kfs = slam.GetKeyframeTrajectory();
  WriteTumTrajectory(out / "trajectory.tum", traj);
  WriteTumTrajectory(out / "keyframes.tum", kfs);
  const lsdslam::PointCloud cloud = slam.GetPointCloud();
  lsdslam::WritePly(out / "cloud.ply", cloud);
  if (!a.mcap.empty()) {
    ros::ResultsMcap r{traj, {}, "/slam/cloud", "intensity", "map", source->input().WallEpochNs().value_or(0)};
    for (const auto& p : cloud) r.cloud.push_back({p.x, p.y, p.z, p.intensity});
    ros::WriteResultsMcap(a.mcap, r);
  }
  const lsdslam::HealthReport health = slam.GetHealth();
  WriteTextFile(out / "health.csv", lsdslam::FrameHealthCsv(slam.GetFrameHealth(), health));
  if (!health.Warning().empty()) std::fprintf(stderr, "lsd_slam_cli: warning: %s\n", health.Warning().c_str());
  const lsdslam::stereo::DisparityStats disp = slam.disparity_stats();
  if (!a.mono && !disp.Warning().empty()) std::fprintf(stderr, "lsd_slam_cli: warning: %s\n", disp.Warning().c_str());
  // The map's scale against the sonar's time of flight (docs/fusion.md "Scale check"); not for an arbitrary-scale mono.
  fusion::SonarCheckResult sonar;
  if (!a.no_sonar_check && !folders && !interrupted && (!a.mono || a.mono_stereo_init)) {
    fusion::SonarCheckOptions sco;
    sco.topics = a.topics;
    sco.stop = signals.token();
    if (!a.sonar_extrinsic.empty()) sco.extrinsic = a.sonar_extrinsic;
    std::vector<Eigen::Vector3f> map;
    for (const auto& p : cloud) map.emplace_back(p.x, p.y, p.z);
    try {  // a bad sonar costs the check, not the SLAM's results (stats.json below)
      sonar = fusion::CheckScaleAgainstSonar(a.input, traj, map, sco);
    } catch (const serdp::Error& e) {
      sonar.skipped = e.what();
    }
    if ((interrupted = signals.interrupted())) sonar = {};  // stopped during the check: no verdict
    const std::string w = !sonar.skipped.empty() ? "scale check skipped: " + sonar.skipped
                          : sonar.check          ? sonar.check->Warning()
                                                 : "";
    if (!w.empty()) std::fprintf(stderr, "lsd_slam_cli: warning: %s\n", w.c_str());
  }
  const double duration = n.duration();
  const auto& g = slam.geometry();
  std::ostringstream js;
  js << "{\n  \"input\": " << JsonString(source->Describe())
     << ",\n  \"mode\": " << JsonString(a.mono ? "mono" : "stereo")
     << ",\n  \"realtime\": " << (a.realtime ? "true" : "false")
     << ",\n  \"interrupted\": " << (interrupted ? "true" : "false") << ",\n  \"rt_priority\": " << rt_priority
     << ",\n  \"threaded\": " << (slam.options().slam.threaded ? "true" : "false")
     << ",\n  \"rectified\": {\"width\": " << g.width << ", \"height\": " << g.height
     << ", \"f_px\": " << JsonNumber(g.f) << ", \"baseline_m\": " << JsonNumber(g.baseline)
     << "},\n  \"frames\": " << read << ",\n  \"frames_processed\": " << processed
     << ",\n  \"frames_dropped\": " << dropped << ",\n  \"frames_unpaired\": " << source->unpaired()
     << ",\n  \"frames_unreadable\": " << bad << ",\n  \"pairs_decoded\": " << ds.decoded
     << ",\n  \"pairs_decoded_ahead\": " << ds.ahead << ",\n  \"pairs_decoded_unused\": " << ds.unused
     << ",\n  \"pairs_wait_ms\": " << JsonNumber(1e3 * ds.wait_s) << ",\n  \"trajectory_poses\": " << traj.size()
     << ",\n  \"keyframes\": " << kfs.size() << ",\n  " << slam.StatsJson(health)
     << ",\n  \"wall_s\": " << JsonNumber(wall_s) << ",\n  \"sequence_s\": " << JsonNumber(duration)
     << ",\n  \"fps\": " << JsonNumber(processed / std::max(wall_s, 1e-9))
     << ",\n  \"realtime_factor\": " << JsonNumber(duration / std::max(wall_s, 1e-9));
  if (sonar.check) js << ",\n  \"scale_check\": " << sonar.check->Json();
  std::string summary;
  if (!a.gt.empty()) {  // an estimate that cannot be evaluated (lost tracking) still writes its stats
    const eval::TrajectoryReport rep = eval::EvaluateTrajectory(a.gt, traj);
    js << ",\n  \"eval\": " << rep.json;
    summary = rep.summary;
    if (!rep.ok) spdlog::warn("--gt: {}", rep.error);
  }
  js << "\n}\n";
  WriteTextFile(out / "stats.json", js.str());
  char line[256];
  std::snprintf(line, sizeof line,
                "frames %lld processed %lld dropped %lld keyframes %zu lost %d fps %.2f realtime_factor %.3f\n",
                static_cast<long long>(read), static_cast<long long>(processed), static_cast<long long>(dropped),
                kfs.size(), slam.timing().slam.frames_lost, processed / std::max(wall_s, 1e-9),
                duration / std::max(wall_s, 1e-9));
  WriteStdout(line + (summary.empty() ? "" : summary + "\n") +
              (interrupted ? "interrupted after " + std::to_string(read) + " frames\n" : "") + "output " +
              out.string() + "\n");
  return interrupted ? exit_code::kInterrupted : exit_code::kOk;
}

}  // namespace

int main(int argc, char** argv) { return serdp::tools::RunTool("lsd_slam_cli", argc, argv, Run); }
