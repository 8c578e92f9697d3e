// serdp_fuse: sonar (+ vision) occupancy fusion on a data set; --bench runs bench/fusion.
//   serdp_fuse INPUT -o DIR [--poses TRAJ.tum] [--extrinsic E.yaml] [--calib C.yaml] [--scene S.ply] [--voxel M]
//              [--no-vision | --no-sonar] [--thin-surface] [--left-topic T ...] [--export-mcap OUT.mcap]
//   serdp_fuse --bench [--pings N] [--beams 512] [--voxel M]
// Contract and outputs: docs/fusion.md.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>

#include "common/run_tool.h"
#include "common/sibling.h"
#include "common/signals.h"
#include "common/topic_flags.h"
#include "core/error.h"
#include "core/exit_codes.h"
#include "core/json.h"
#include "core/logging.h"
#include "core/output.h"
#include "core/progress.h"
#include "core/yaml.h"
#include "fusion/pipeline.h"
#include "fusion/surface.h"
#include "fusion/voxel_grid.h"
#include "ros/export/results.h"

namespace {

using namespace serdp;

// Six significant digits, as the summary always had; a non-finite value is null.
std::string Num(double v) { return JsonNumber(v, 6); }

std::optional<Eigen::AlignedBox3d> ParseBounds(const std::string& s) {
  if (s.empty()) return std::nullopt;
  double v[6];
  if (std::sscanf(s.c_str(), "%lf,%lf,%lf,%lf,%lf,%lf", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5]) != 6)
    throw InvalidArgument("--bounds expects xmin,ymin,zmin,xmax,ymax,zmax, got '" + s + "'");
  for (double x : v)
    if (!std::isfinite(x)) throw InvalidArgument("--bounds must be finite numbers, got '" + s + "'");
  Eigen::AlignedBox3d b(Eigen::Vector3d(v[0], v[1], v[2]), Eigen::Vector3d(v[3], v[4], v[5]));
  if (b.isEmpty() || (b.max() - b.min()).minCoeff() <= 0) throw InvalidArgument("--bounds box is empty: " + s);
  return b;
}

struct FuseArgs {
  bool quiet = false, force = false;
  double max_memory_mb = 4096;
  std::string input, out, poses, extrinsic, calib, scene, bounds, mcap;
  bool voxels_csv = false, thin_surface = false, sonar_support = false, no_echo_plane = false;
  float occluded_share = fusion::VoxelGridOptions{}.sonar_decides_below_occluded_share;
  float behind_share = fusion::VoxelGridOptions{}.behind_sonar_shadow_share;
  float behind_hit_share = fusion::VoxelGridOptions{}.behind_hit_max_share;
  float behind_occluded_share = fusion::VoxelGridOptions{}.behind_min_occluded_share;
  float behind_lone_share = fusion::VoxelGridOptions{}.behind_lone_shadow_share;
  double voxel = 0.01;
  bool no_vision = false, no_sonar = false;
  int max_frames = 0;
  double max_pose_gap = 0.2;
  input::RosTopics topics;
  std::stop_token stop;
};

int Fuse(const FuseArgs& a) {
  namespace fs = std::filesystem;
  if (!fs::exists(a.input)) throw serdp::NoInputError("input not found: " + a.input);
  for (const std::string* p : {&a.poses, &a.extrinsic, &a.calib, &a.scene})
    if (!p->empty() && !fs::exists(*p)) throw serdp::NoInputError("file not found: " + *p);
  fusion::PipelineOptions o;
  o.grid.voxel_size = a.voxel;
  o.vision = !a.no_vision;
  o.sonar = !a.no_sonar;
  o.max_frames = a.max_frames;
  o.max_pose_gap = a.max_pose_gap;
  if (!a.poses.empty()) o.poses = a.poses;
  if (!a.extrinsic.empty()) o.extrinsic = a.extrinsic;
  if (!a.calib.empty()) o.calibration = a.calib;
  if (!a.scene.empty()) o.scene = a.scene;
  o.bounds = ParseBounds(a.bounds);
  o.stop = a.stop;
  o.max_memory_mb = a.max_memory_mb;
  o.topics = a.topics;
  o.visual.thin_surface = a.thin_surface;
  if (a.sonar_support) o.acoustic.support_passes = 1;
  if (a.no_echo_plane) o.acoustic.echo_plane = false;
  o.grid.sonar_decides_below_occluded_share = a.occluded_share;
  o.grid.behind_sonar_shadow_share = a.behind_share;
  o.grid.behind_hit_max_share = a.behind_hit_share;
  o.grid.behind_min_occluded_share = a.behind_occluded_share;
  o.grid.behind_lone_shadow_share = a.behind_lone_share;
  o.log_sonar_shadow = a.voxels_csv;
  const fs::path out(a.out);
  CheckOutput(out, OutputKind::kFolder, a.force, {a.input, a.poses, a.extrinsic, a.calib, a.scene}, "-o");
  if (!a.mcap.empty())
    CheckOutput(a.mcap, OutputKind::kFile, a.force, {a.input, a.poses, a.extrinsic, a.calib, a.scene}, "--export-mcap");
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec || !fs::is_directory(out)) throw serdp::CantCreateError("cannot create output directory " + out.string());
  YamlWriter opts;  // the options it ran with
  o.Describe(opts.Field("input", a.input));
  opts.Save(out / "options.yaml");

  // One bar per stage, on a terminal only (core/progress.h).
  std::unique_ptr<ProgressBar> bar;
  std::string stage;
  o.progress = [&](const char* s, int64_t done, int64_t total) {
    if (stage != s) bar = std::make_unique<ProgressBar>(total, stage = s, a.quiet);
    bar->Update(done);
  };
  const auto t0 = std::chrono::steady_clock::now();
  fusion::PipelineResult r = fusion::RunPipeline(a.input, o);
  bar.reset();
  const auto t1 = std::chrono::steady_clock::now();
  fusion::WriteOccupiedPly(out / "occupied.ply", r.grid);
  if (a.voxels_csv) fusion::WriteVoxelsCsv(out / "voxels.csv", r.grid, r.shadow_log ? &*r.shadow_log : nullptr);
  if (!a.mcap.empty()) {  // occupied.ply's voxels, in its order, and the poses used
    ros::ResultsMcap rm{r.trajectory, {}, "/fusion/occupied", "source", "map", r.wall_epoch_ns};
    r.grid.ForEach([&](const fusion::VoxelKey& k, const fusion::Voxel& v) {
      if (!r.grid.IsOccupied(k, v)) return;
      const Eigen::Vector3d c = r.grid.CenterOf(k);
      rm.cloud.push_back({static_cast<float>(c.x()), static_cast<float>(c.y()), static_cast<float>(c.z()),
                          static_cast<float>(fusion::VoxelGrid::SourceOf(v))});
    });
    ros::WriteResultsMcap(a.mcap, rm);
  }
  const fusion::Mesh mesh = fusion::ExtractSurface(r.grid);
  fusion::WriteMeshPly(out / "mesh.ply", mesh);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const auto& s = r.stats;
  const auto occ = r.grid.OccupiedBySource();
  const double block_m3 = std::pow(fusion::VoxelGrid::kBlockSide * a.voxel, 3);
  std::string bounds = "null";  // unknown when stopped before the working volume was set
  if (!s.bounds.isEmpty())
    bounds = "[" + Num(s.bounds.min().x()) + ", " + Num(s.bounds.min().y()) + ", " + Num(s.bounds.min().z()) + ", " +
             Num(s.bounds.max().x()) + ", " + Num(s.bounds.max().y()) + ", " + Num(s.bounds.max().z()) + "]";
  std::ostringstream js;
  js << "{\n  \"input\": \"" << JsonEscape(a.input) << "\",\n  \"input_kind\": \"" << s.input_kind
     << "\",\n  \"pose_source\": \"" << s.pose_source
     << "\",\n  \"aligned_to_groundtruth\": " << (s.aligned_to_groundtruth ? "true" : "false")
     << ",\n  \"frames\": " << s.frames << ",\n  \"keyframes\": " << s.keyframes
     << ",\n  \"depth_maps_fused\": " << s.depth_maps_fused << ",\n  \"depth_maps_skipped\": " << s.depth_maps_skipped
     << ",\n  \"depth_maps_from_slam\": " << s.depth_maps_from_slam << ",\n  \"pings\": " << s.pings
     << ",\n  \"pings_fused\": " << s.pings_fused << ",\n  \"pings_without_pose\": " << s.pings_without_pose
     << ",\n  \"pings_unparsable\": " << s.pings_unparsable << ",\n  \"voxel_m\": " << Num(a.voxel)
     << ",\n  \"interrupted\": " << (s.interrupted ? "true" : "false");
  if (s.interrupted) js << ",\n  \"interrupted_in\": \"" << s.interrupted_in << "\"";
  js << ",\n  \"bounds\": " << bounds << ",\n  \"bounds_source\": \"" << s.bounds_source << "\"";
  if (s.bounds_source == "auto") js << ",\n  \"bounds_reach_m\": " << Num(s.bounds_reach_m);
  js << ",\n  \"blocks\": " << r.grid.num_blocks()
     << ",\n  \"voxels_allocated\": " << r.grid.num_blocks() * fusion::VoxelGrid::kBlockVoxels
     << ",\n  \"voxels_occupied\": {\"sonar\": " << occ[1] << ", \"vision\": " << occ[2] << ", \"both\": " << occ[3]
     << "},\n  \"mesh_vertices\": " << mesh.vertices.size() << ", \"mesh_triangles\": " << mesh.triangles.size()
     << ",\n  \"memory_bytes\": " << r.grid.MemoryBytes()
     << ",\n  \"mapped_m3\": " << Num(static_cast<double>(r.grid.num_blocks()) * block_m3)
     << ",\n  \"timing_s\": {\"slam\": " << Num(s.seconds_slam) << ", \"sonar\": " << Num(s.seconds_sonar)
     << ", \"vision\": " << Num(s.seconds_vision)
     << ", \"pipeline\": " << Num(std::chrono::duration<double>(t1 - t0).count()) << ", \"total\": " << Num(wall)
     << "},\n  \"sonar_pings_per_s\": " << Num(s.pings_fused / std::max(s.seconds_sonar, 1e-9));
  if (s.slam_ate_m >= 0) js << ",\n  \"slam_ate_m\": " << Num(s.slam_ate_m);
  if (s.scale_check) js << ",\n  \"scale_check\": " << s.scale_check->Json();
  double iou = -1;
  if (!r.true_surface.empty() && !s.bounds.isEmpty()) {
    const fusion::SurfaceMetrics m = fusion::EvaluateSurface(r.grid, r.true_surface, s.bounds);
    iou = m.iou;
    js << ",\n  \"iou\": " << Num(m.iou) << ",\n  \"precision\": " << Num(m.precision)
       << ",\n  \"recall\": " << Num(m.recall);
  }
  js << "\n}\n";
  WriteTextFile(out / "stats.json", js.str());
  char line[256];
  std::snprintf(line, sizeof line, "pings %lld fused %lld depth_maps %lld occupied %lld poses %s",
                static_cast<long long>(s.pings), static_cast<long long>(s.pings_fused),
                static_cast<long long>(s.depth_maps_fused), static_cast<long long>(occ[1] + occ[2] + occ[3]),
                s.pose_source.c_str());
  std::string text = line;
  if (iou >= 0) {
    std::snprintf(line, sizeof line, " iou %.4f", iou);
    text += line;
  }
  if (!s.bounds.isEmpty()) {
    std::snprintf(line, sizeof line, "\nbounds %s %s (%.2f m^3)", bounds.c_str(), s.bounds_source.c_str(),
                  s.bounds.volume());
    text += line;
  }
  if (s.interrupted) text += "\ninterrupted in the " + s.interrupted_in + " stage";
  text += "\noutput " + out.string() + "\n";
  WriteStdout(text);
  return s.interrupted ? exit_code::kInterrupted : exit_code::kOk;
}

int Run(int argc, char** argv) {
  CLI::App app{"serdp_fuse: sonar + vision occupancy fusion"};
  bool bench = false;
  int pings = 80, beams = 512, verbosity = 0;
  double voxel = 0.01;
  FuseArgs fa;
  app.add_option("input", fa.input, "serdp_sim data set folder, a serdp_recorder .mov, an .mcap or a ROS 1 .bag");
  app.add_option("-o,--output", fa.out, "output directory (occupied.ply, mesh.ply, stats.json)");
  app.add_option("--poses", fa.poses, "left-camera trajectory (TUM); default: run the stereo SLAM");
  app.add_option("--extrinsic", fa.extrinsic, "camera-to-sonar extrinsic YAML (default: beside the input)");
  app.add_option("--calib", fa.calib, "stereo calibration YAML (default: beside the input / .mov metadata)");
  app.add_option("--scene", fa.scene, "true surface PLY to evaluate against (default: the data set's scene.ply)");
  auto* nv =
      app.add_flag("--no-vision", fa.no_vision, "sonar only (the stereo SLAM still gives poses without --poses)");
  app.add_flag("--no-sonar", fa.no_sonar, "vision only (for comparisons)")->excludes(nv);
  app.add_option("--bounds", fa.bounds, "working volume xmin,ymin,zmin,xmax,ymax,zmax (m); default: from the returns");
  app.add_option("--max-frames", fa.max_frames, "stereo frames to read (0 = all)")->check(CLI::NonNegativeNumber);
  app.add_option("--max-pose-gap", fa.max_pose_gap,
                 "pings up to this many seconds past either end of the trajectory use the end pose (the last good "
                 "pose when the optics are lost); farther ones are skipped and counted")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--thin-surface", fa.thin_surface,
               "camera hits only where the rays' averaged signed distance crosses zero (docs/fusion.md)");
  app.add_flag("--sonar-support", fa.sonar_support,
               "two sonar passes: arcs spread by the first pass's support and the cameras (docs/fusion.md)");
  app.add_flag("--no-sonar-echo-plane", fa.no_echo_plane,
               "spread every return evenly along its elevation arc (default: a beam's first run of returns is read "
               "as one plane across the aperture; docs/fusion.md)");
  // Shares in [0, 1] (0 = off), docs/fusion.md "serdp_fuse".
  auto share = [&](const char* name, float& v, const std::string& help) {
    app.add_option(name, v, help)->check(CLI::Range(0.0, 1.0))->capture_default_str();
  };
  share("--sonar-decides-below-occluded-share", fa.occluded_share,
        "the sonar decides where fewer than this share of the depth maps saw a voxel occluded (0 = off)");
  share("--behind-sonar-shadow-share", fa.behind_share,
        "drop camera hits behind the cameras' own surfaces that the sonar hears from behind a nearer surface "
        "in at least this share of its pings (0 = off)");
  share("--behind-hit-max-share", fa.behind_hit_share,
        "... and that at most this share of the depth maps seeing them put a surface in");
  share("--behind-min-occluded-share", fa.behind_occluded_share,
        "... and that at least this share of the occlusion-marking depth maps saw behind a surface");
  share("--behind-lone-shadow-share", fa.behind_lone_share,
        "drop camera hits a single depth map made, behind the cameras' surfaces in fewer maps, that the sonar "
        "hears from behind in at least this share of its pings (0 = off)");
  app.add_flag("--voxels", fa.voxels_csv, "also write DIR/voxels.csv (per-voxel evidence, for diagnostics)");
  tools::AddTopicFlags(app, fa.topics);
  app.add_option(
      "--export-mcap", fa.mcap,
      "also write /fusion/occupied (PointCloud2: x y z source), /slam/pose, /slam/path as MCAP (docs/ros.md)");
  app.add_flag("--bench", bench, "benchmark the acoustic update (pings/s, memory per m^3)");
  app.add_option("--pings", pings, "benchmark: number of pings")->check(CLI::Range(1, 100000));
  app.add_option("--beams", beams, "benchmark: beams per ping")->check(CLI::IsMember({256, 512}));
  app.add_option("--voxel", voxel, "voxel size <m>")->check(CLI::Range(0.001, 0.5));
  app.add_flag("-v", verbosity, "more logging");
  app.add_option("--max-memory-mb", fa.max_memory_mb,
                 "refuse a working volume whose grid could need more memory than this (MB)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_flag("--force", fa.force, "write into a non-empty output directory (replacing its files)");
  app.add_flag("-q,--quiet", fa.quiet, "warnings and errors only, no progress bar");
  tools::Parse(app, argc, argv);
  InitLogging({fa.quiet ? -1 : verbosity});
  if (bench) {
    char v[32];
    std::snprintf(v, sizeof v, "%.17g", voxel);
    tools::ExecSibling("serdp_bench_fusion",
                       {"--pings", std::to_string(pings), "--beams", std::to_string(beams), "--voxel", v});
  }
  if (fa.input.empty() || fa.out.empty()) throw InvalidArgument("need INPUT and -o DIR (or --bench)");
  fa.voxel = voxel;
  const tools::SignalStop signals;  // after --bench's exec (which would inherit the blocked mask), before any thread
  fa.stop = signals.token();
  return Fuse(fa);
}

}  // namespace

int main(int argc, char** argv) { return serdp::tools::RunTool("serdp_fuse", argc, argv, Run); }
