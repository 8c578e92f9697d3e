// serdp_stereo: disparity of a stereo pair as PFM (docs/stereo.md).
#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "common/run_tool.h"
#include "core/calibration_io.h"
#include "core/error.h"
#include "core/exit_codes.h"
#include "core/logging.h"
#include "core/output.h"
#include "core/yaml.h"
#include "lsdslam/stereo/disparity.h"
#include "lsdslam/stereo/pfm.h"
#include "lsdslam/stereo/rectifier.h"
#include "lsdslam/stereo/sgm.h"

namespace {

using namespace serdp;
using namespace serdp::lsdslam::stereo;
using Clock = std::chrono::steady_clock;

struct Args {
  std::string left, right, out, method = "serdp", calib, gt;
  int max_disp = 128;
  double gt_scale = 1.0;
  bool bench = false, quiet = false, force = false;
  int repeat = 10;
  lsdslam::stereo::SgmOptions sgm;
  int verbosity = 0;
  double max_memory_mb = 4096;
};

cv::Mat LoadImage(const std::string& path) {
  cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (img.empty()) throw NoInputError("cannot read image " + path);
  return img;
}

cv::Mat LoadGroundTruth(const std::string& path, double scale) {
  cv::Mat gt;
  if (path.size() > 4 && path.substr(path.size() - 4) == ".pfm") {
    gt = ReadPfm(path);
  } else {
    cv::Mat raw = cv::imread(path, cv::IMREAD_UNCHANGED);
    if (raw.empty() || raw.channels() != 1)
      throw NoInputError("cannot read ground truth " + path + " (grey PNG or PFM)");
    raw.convertTo(gt, CV_32F);
  }
  return gt / scale;
}

double TimeMs(const std::function<void()>& f) {
  const auto t0 = Clock::now();
  f();
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

int Run(int argc, char** argv) {
  CLI::App app{"serdp_stereo: left-view disparity of a rectified stereo pair, written as PFM"};
  app.footer(
      "Exit codes: 0 ok, 2 usage (also: a pair too narrow for --max-disp, or above --max-memory-mb), 65 bad "
      "calibration/ground truth, 66 unreadable input, 73 cannot create output or it exists (without --force), 74 "
      "write error, 1 other.");
  Args a;
  app.add_option("LEFT", a.left, "left image")->required();
  app.add_option("RIGHT", a.right, "right image")->required();
  app.add_option("-o", a.out, "output disparity (PFM, little-endian, +inf = no match)")->required();
  app.add_option("--method", a.method,
                 "dense (serdp's SGM, the depth the map uses), serdp (semi-dense, for tracking) or sgbm (OpenCV "
                 "SGBM_3WAY)")
      ->check(CLI::IsMember({"dense", "serdp", "sgbm"}))
      ->capture_default_str();
  app.add_option("--max-disp", a.max_disp, "disparity search range [px]")
      ->check(CLI::Range(3, 1024))
      ->capture_default_str();
  app.add_option("--calib", a.calib,
                 "rectify first: OpenCV stereo YAML, EuRoC mav0 folder or cam0/sensor.yaml, or LEFT.yaml,RIGHT.yaml "
                 "(ROS camera_info pair)");
  app.add_option("--gt", a.gt, "ground-truth disparity (grey PNG or PFM; 0 = unknown) to score against");
  app.add_option("--gt-scale", a.gt_scale, "ground truth d = value / K")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--p1", a.sgm.p1, "dense: SGM penalty for a 1 px disparity step")->capture_default_str();
  app.add_option("--p2", a.sgm.p2, "dense: SGM penalty for a larger step")->capture_default_str();
  app.add_option("--p2-grad", a.sgm.p2_grad, "dense: P2 / (1 + |dI| / K) across edges, 0 = constant")
      ->capture_default_str();
  app.add_option("--paths", a.sgm.paths, "dense: SGM paths, 8 or 4")->capture_default_str();
  app.add_option("--uniqueness", a.sgm.uniqueness, "dense: required margin of the best cost (fraction)")
      ->capture_default_str();
  app.add_flag("--bench", a.bench, "also time serdp and OpenCV SGBM_3WAY on the same pair and print the ratio");
  app.add_option("--repeat", a.repeat, "runs per method for --bench")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  app.add_option("--max-memory-mb", a.max_memory_mb, "refuse a pair whose matching would need more memory (MB)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_flag("--force", a.force, "replace an existing output (never one of the inputs)");
  app.add_flag("-v", a.verbosity, "more log output on stderr");
  app.add_flag("-q,--quiet", a.quiet, "warnings and errors only");
  tools::Parse(app, argc, argv);
  InitLogging({a.quiet ? -1 : a.verbosity});
  if (!std::isfinite(a.gt_scale)) throw InvalidArgument("--gt-scale must be a finite number");
  if (!std::isfinite(a.max_memory_mb)) throw InvalidArgument("--max-memory-mb must be a finite number");
  // An unreadable image is reported once, by LoadImage, not also by OpenCV's own warning.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
  MatcherOptions mo;
  mo.max_disparity = a.max_disp;
  SgbmOptions so;
  so.max_disparity = a.max_disp;
  SgmOptions go = a.sgm;
  go.max_disparity = a.max_disp;
  cv::Mat left = LoadImage(a.left), right = LoadImage(a.right);
  // After the inputs (a missing one is reported as such), before any work.
  const std::vector<std::filesystem::path> inputs{a.left, a.right, a.calib, a.gt};
  CheckOutput(a.out, OutputKind::kFile, a.force, inputs, "-o");
  CheckOutput(OptionsPathBeside(a.out), OutputKind::kFile, a.force, inputs, "the options file of -o");
  if (!a.calib.empty()) {
    const StereoRectifier rect(LoadStereoCalibration(a.calib));
    cv::Mat l, r;
    rect.Rectify(left, right, &l, &r);
    left = l, right = r;
    std::printf("rectified f %.3f px, baseline %.6f m\n", rect.Geometry().f, rect.Geometry().baseline);
  }
  if (left.size() != right.size()) throw FormatError("left and right sizes differ");
  const double need = a.method == "serdp"   ? SerdpDisparityBytes(left.size(), mo)
                      : a.method == "dense" ? SgmDisparityBytes(left.size(), go)
                                            : SgbmDisparityBytes(left.size(), so);
  if (need > a.max_memory_mb * 1e6) {
    char msg[256];
    std::snprintf(msg, sizeof msg,
                  "a %dx%d pair needs about %.1f GB to match (%s), above the limit --max-memory-mb %.0f", left.cols,
                  left.rows, need / 1e9, a.method.c_str(), a.max_memory_mb);
    throw InvalidArgument(msg);
  }
  DisparityMap result;
  auto run = [&] {
    result = a.method == "serdp"   ? ComputeSerdpDisparity(left, right, mo)
             : a.method == "dense" ? ComputeSgmDisparity(left, right, go)
                                   : ComputeSgbmDisparity(left, right, so);
  };
  const auto t0 = Clock::now();
  run();
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  WritePfm(a.out, result.disparity);
  YamlWriter opts;  // the options it ran with, beside the output
  opts.Field("left", a.left).Field("right", a.right).Field("calib", a.calib).Field("method", a.method);
  if (a.method == "serdp")
    opts.Section("matcher", mo);
  else if (a.method == "dense")
    opts.Section("sgm", go);
  else
    opts.Section("sgbm", so);
  opts.Save(OptionsPathBeside(a.out));
  std::printf("method %s\nsize %dx%d\ndensity %.4f\ntime_ms %.2f\n", a.method.c_str(), left.cols, left.rows,
              result.Density(), ms);
  if (!a.gt.empty()) {
    const auto s = ScoreDisparity(result.disparity, LoadGroundTruth(a.gt, a.gt_scale));
    std::printf("bad1 %.4f\nbad2 %.4f\nmae %.4f\ngt_coverage %.4f\n", s.bad1, s.bad2, s.mean_abs_error, s.gt_coverage);
  }
  if (a.bench) {
    DisparityMap tmp;
    // Interleaved, so a change of machine load hits all three alike.
    const std::function<void()> dense = [&] { tmp = ComputeSgmDisparity(left, right, go); };
    const std::function<void()> semi = [&] { tmp = ComputeSerdpDisparity(left, right, mo); };
    const std::function<void()> sgbm = [&] { tmp = ComputeSgbmDisparity(left, right, so); };
    dense(), semi(), sgbm();  // warm-up (allocations, thread pool)
    double ms_dense = 0, ms_serdp = 0, ms_sgbm = 0;
    for (int i = 0; i < a.repeat; ++i) ms_dense += TimeMs(dense), ms_serdp += TimeMs(semi), ms_sgbm += TimeMs(sgbm);
    ms_dense /= a.repeat, ms_serdp /= a.repeat, ms_sgbm /= a.repeat;
    std::printf(
        "bench_dense_ms %.3f\nbench_serdp_ms %.3f\nbench_sgbm3way_ms %.3f\nbench_ratio_dense_over_sgbm "
        "%.3f\nbench_ratio_serdp_over_sgbm %.3f\nbench_simd %s\n",
        ms_dense, ms_serdp, ms_sgbm, ms_dense / ms_sgbm, ms_serdp / ms_sgbm, SgmUsesAvx2() ? "avx2" : "sse2");
  }
  return exit_code::kOk;
}

}  // namespace

int main(int argc, char** argv) { return serdp::tools::RunTool("serdp_stereo", argc, argv, Run); }
