// serdp_eval: trajectory accuracy (APE/ATE and RPE) with evo-compatible numbers.
// Contract: docs/eval.md.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>
#include <optional>
#include <string>

#include "common/run_tool.h"
#include "core/error.h"
#include "core/exit_codes.h"
#include "core/json.h"
#include "core/logging.h"
#include "core/output.h"
#include "core/yaml.h"
#include "eval/metrics.h"
#include "eval/plot.h"
#include "eval/pose_track.h"

namespace {

using namespace serdp;

struct Common {
  std::string gt, est, format = "auto", gt_times, est_times, align;
  double max_dt = 0.01, t_offset = 0;
  bool json = false, quiet = false, force = false;
  int verbosity = 0;
};

void AddCommon(CLI::App* c, Common* o, const std::string& default_align) {
  o->align = default_align;
  c->add_option("GT", o->gt, "reference trajectory (TUM, EuRoC CSV or KITTI)")->required();
  c->add_option("EST", o->est, "estimated trajectory")->required();
  c->add_option("--format", o->format, "file format of both files; auto detects per file")
      ->check(CLI::IsMember({"auto", "tum", "euroc", "kitti"}))
      ->capture_default_str();
  c->add_option("--gt-times", o->gt_times, "KITTI times file for GT (default: <GT stem>_times.txt or times.txt)");
  c->add_option("--est-times", o->est_times, "KITTI times file for EST (default: <EST stem>_times.txt or times.txt)");
  c->add_option("--align", o->align, "Umeyama alignment of EST positions onto GT")
      ->check(CLI::IsMember({"none", "se3", "sim3"}))
      ->capture_default_str();
  c->add_option("--max-dt", o->max_dt, "max. timestamp difference for association [s]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  c->add_option("--t-offset", o->t_offset, "offset added to EST timestamps [s]")->capture_default_str();
  c->add_flag("--json", o->json, "print one JSON object instead of text");
  c->add_flag("-v", o->verbosity, "more log output on stderr");
  c->add_flag("-q,--quiet", o->quiet, "warnings and errors only");
  c->add_flag("--force", o->force, "write plots into a non-empty --plot folder");
}

eval::PoseTrack Load(const std::string& path, const std::string& format, const std::string& times) {
  eval::ReadOptions ro;
  ro.format = eval::ParseTrajectoryFormat(format);
  if (!times.empty()) ro.kitti_times = times;
  return eval::ReadPoseTrack(path, ro);
}

void PrintStats(const char* metric, const Common& o, size_t pairs, const eval::ErrorStatistics& s,
                const eval::Sim3* alignment, const std::string& extra_json, const std::string& extra_text) {
  if (o.json) {
    std::printf(
        "{\"metric\": \"%s\", \"align\": \"%s\", \"pairs\": %zu, \"rmse\": %.9g, \"mean\": %.9g, "
        "\"median\": %.9g, \"std\": %.9g, \"min\": %.9g, \"max\": %.9g, \"sse\": %.9g",
        metric, o.align.c_str(), pairs, s.rmse, s.mean, s.median, s.std, s.min, s.max, s.sse);
    if (alignment) {
      std::printf(", \"scale\": %.9g, \"rotation\": [", alignment->s);
      for (int k = 0; k < 9; ++k) std::printf(k ? ", %.12g" : "%.12g", alignment->R(k / 3, k % 3));
      std::printf("], \"translation\": [%.12g, %.12g, %.12g]", alignment->t.x(), alignment->t.y(), alignment->t.z());
    }
    std::printf("%s}\n", extra_json.c_str());
    return;
  }
  std::printf("%s (translation, m), align %s\n", metric, o.align.c_str());
  std::printf("pairs   %zu\n", pairs);
  std::printf("rmse    %.6f\nmean    %.6f\nmedian  %.6f\nstd     %.6f\nmin     %.6f\nmax     %.6f\n", s.rmse, s.mean,
              s.median, s.std, s.min, s.max);
  if (alignment && o.align == "sim3") std::printf("scale   %.6f\n", alignment->s);
  std::printf("%s", extra_text.c_str());
}

int Run(int argc, char** argv) {
  CLI::App app{"serdp_eval: absolute/relative trajectory error, evo-compatible (docs/eval.md)"};
  app.require_subcommand(1);
  app.footer(
      "Exit codes: 0 ok, 2 usage, 65 malformed input / nothing associated, 66 missing input, "
      "73 plot folder not creatable (or not empty, without --force), 74 write error, 1 other.");
  Common ate_o, rpe_o;
  auto* ate = app.add_subcommand("ate", "absolute trajectory (pose) error after alignment");
  AddCommon(ate, &ate_o, "se3");
  std::string plot_dir;
  eval::PlotOptions plot;
  std::vector<double> center;
  ate->add_option("--plot", plot_dir, "write xy.png, xyz.png, xyz_error.png, rpy.png into DIR");
  ate->add_option("--circle", plot.circle_radius, "draw a circle of radius R [m] in xy.png")
      ->check(CLI::NonNegativeNumber);
  ate->add_option("--circle-center", center, "circle centre X Y [m] (default: circle fit of GT)")->expected(2);
  auto* rpe = app.add_subcommand("rpe", "relative pose error (drift)");
  AddCommon(rpe, &rpe_o, "none");
  eval::RpeOptions ro;
  std::string unit = "frames";
  rpe->add_option("--delta", ro.delta, "pair distance, in --unit")->required()->check(CLI::PositiveNumber);
  rpe->add_option("--unit", unit, "unit of --delta: m (travelled path) or frames")
      ->check(CLI::IsMember({"m", "frames"}))
      ->capture_default_str();
  rpe->add_flag("--all-pairs", ro.all_pairs, "a pair from every pose instead of consecutive pairs");

  tools::Parse(app, argc, argv);
  const Common& o = ate->parsed() ? ate_o : rpe_o;
  InitLogging({o.quiet ? -1 : o.verbosity});
  if (!plot_dir.empty()) CheckOutput(plot_dir, OutputKind::kFolder, o.force, {o.gt, o.est}, "--plot");
  const auto gt = Load(o.gt, o.format, o.gt_times);
  const auto est = Load(o.est, o.format, o.est_times);
  eval::AssociationOptions assoc;
  assoc.max_diff = o.max_dt;
  assoc.offset = o.t_offset;
  if (ate->parsed()) {
    eval::ApeOptions ao;
    ao.align = eval::ParseAlignMode(o.align);
    ao.association = assoc;
    const auto r = eval::ComputeApe(gt, est, ao);
    std::string extra_json, extra_text;
    if (!plot_dir.empty()) {
      if (center.size() == 2) plot.circle_center_given = true, plot.circle_cx = center[0], plot.circle_cy = center[1];
      plot.reference_name = "GT";
      plot.estimate_name = "estimate";
      const auto files = eval::WriteApePlots(plot_dir, r, plot);
      YamlWriter()
          .Field("gt", o.gt)
          .Field("est", o.est)
          .Section("ape", ao)
          .Section("plot", plot)
          .Save(std::filesystem::path(plot_dir) / "options.yaml");  // the options it ran with, beside the plots
      extra_json = ", \"plots\": [";
      for (size_t i = 0; i < files.size(); ++i) extra_json += (i ? ", " : "") + JsonString(files[i].string());
      extra_json += "]";
      for (const auto& f : files) extra_text += "plot    " + f.string() + "\n";
    }
    PrintStats("APE", o, r.errors.size(), r.stats, ao.align == eval::AlignMode::kNone ? nullptr : &r.alignment,
               extra_json, extra_text);
  } else {
    ro.unit = eval::ParseDeltaUnit(unit);
    ro.align = eval::ParseAlignMode(o.align);
    ro.association = assoc;
    const auto r = eval::ComputeRpe(gt, est, ro);
    char buf[128];
    std::snprintf(buf, sizeof(buf), ", \"delta\": %.9g, \"unit\": \"%s\"", ro.delta, unit.c_str());
    std::string extra_text = "delta   " + std::to_string(ro.delta) + " " + unit + "\n";
    eval::Sim3 s;
    s.s = r.scale;
    PrintStats("RPE", o, r.errors.size(), r.stats, ro.align == eval::AlignMode::kSim3 ? &s : nullptr, buf, extra_text);
  }
  return exit_code::kOk;
}

}  // namespace

int main(int argc, char** argv) { return serdp::tools::RunTool("serdp_eval", argc, argv, Run); }
