// serdp_stereo: disparity of a stereo pair as PFM (docs/stereo.md).
#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cstdio>
#include <functional>
#include <optional>
#include <string>

#include "core/calibration_io.h"
#include "core/error.h"
#include "core/exit_codes.h"
#include "core/logging.h"
#include "lsdslam/stereo/disparity.h"
#include "lsdslam/stereo/pfm.h"
#include "lsdslam/stereo/rectifier.h"

namespace {

using namespace serdp;
using namespace serdp::lsdslam::stereo;
using Clock = std::chrono::steady_clock;

struct Args {
  std::string left, right, out, method = "serdp", calib, gt;
  int max_disp = 128;
  double gt_scale = 1.0;
  bool bench = false;
  int repeat = 10;
  int verbosity = 0;
};

class InputError : public serdp::Error {
 public:
  using Error::Error;
};

cv::Mat LoadImage(const std::string& path) {
  cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (img.empty()) throw InputError("cannot read image " + path);
  return img;
}

cv::Mat LoadGroundTruth(const std::string& path, double scale) {
  cv::Mat gt;
  if (path.size() > 4 && path.substr(path.size() - 4) == ".pfm") {
    gt = ReadPfm(path);
  } else {
    cv::Mat raw = cv::imread(path, cv::IMREAD_UNCHANGED);
    if (raw.empty() || raw.channels() != 1) throw InputError("cannot read ground truth " + path + " (grey PNG or PFM)");
    raw.convertTo(gt, CV_32F);
  }
  return gt / scale;
}

double TimeMs(const std::function<void()>& f, int repeat) {
  f();  // warm-up (allocations, thread pool)
  const auto t0 = Clock::now();
  for (int i = 0; i < repeat; ++i) f();
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count() / repeat;
}

int Run(int argc, char** argv) {
  CLI::App app{"serdp_stereo: left-view disparity of a rectified stereo pair, written as PFM"};
  app.footer(
      "Exit codes: 0 ok, 2 usage, 65 bad calibration/ground truth, 66 unreadable input, 73 cannot write output, 1 "
      "other.");
  Args a;
  app.add_option("LEFT", a.left, "left image")->required();
  app.add_option("RIGHT", a.right, "right image")->required();
  app.add_option("-o", a.out, "output disparity (PFM, little-endian, +inf = no match)")->required();
  app.add_option("--method", a.method, "serdp (semi-dense, for SLAM) or sgbm (OpenCV SGBM_3WAY, dense)")
      ->check(CLI::IsMember({"serdp", "sgbm"}))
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
  app.add_flag("--bench", a.bench, "also time serdp and OpenCV SGBM_3WAY on the same pair and print the ratio");
  app.add_option("--repeat", a.repeat, "runs per method for --bench")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  app.add_flag("-v", a.verbosity, "more log output on stderr");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? exit_code::kOk : exit_code::kUsage;
  }
  InitLogging({a.verbosity});
  try {
    cv::Mat left = LoadImage(a.left), right = LoadImage(a.right);
    if (!a.calib.empty()) {
      const StereoRectifier rect(LoadStereoCalibration(a.calib));
      cv::Mat l, r;
      rect.Rectify(left, right, &l, &r);
      left = l, right = r;
      std::printf("rectified f %.3f px, baseline %.6f m\n", rect.Geometry().f, rect.Geometry().baseline);
    }
    if (left.size() != right.size()) throw InputError("left and right sizes differ");
    MatcherOptions mo;
    mo.max_disparity = a.max_disp;
    SgbmOptions so;
    so.max_disparity = a.max_disp;
    DisparityMap result;
    auto run = [&] {
      result = a.method == "serdp" ? ComputeSerdpDisparity(left, right, mo) : ComputeSgbmDisparity(left, right, so);
    };
    const auto t0 = Clock::now();
    run();
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    WritePfm(a.out, result.disparity);
    std::printf("method %s\nsize %dx%d\ndensity %.4f\ntime_ms %.2f\n", a.method.c_str(), left.cols, left.rows,
                result.Density(), ms);
    if (!a.gt.empty()) {
      const auto s = ScoreDisparity(result.disparity, LoadGroundTruth(a.gt, a.gt_scale));
      std::printf("bad1 %.4f\nbad2 %.4f\nmae %.4f\ngt_coverage %.4f\n", s.bad1, s.bad2, s.mean_abs_error,
                  s.gt_coverage);
    }
    if (a.bench) {
      DisparityMap tmp;
      const double ms_serdp = TimeMs([&] { tmp = ComputeSerdpDisparity(left, right, mo); }, a.repeat);
      const double ms_sgbm = TimeMs([&] { tmp = ComputeSgbmDisparity(left, right, so); }, a.repeat);
      std::printf("bench_serdp_ms %.3f\nbench_sgbm3way_ms %.3f\nbench_ratio_serdp_over_sgbm %.3f\n", ms_serdp, ms_sgbm,
                  ms_serdp / ms_sgbm);
    }
  } catch (const InputError& e) {
    std::fprintf(stderr, "serdp_stereo: %s\n", e.what());
    return exit_code::kNoInput;
  } catch (const serdp::IoError& e) {
    std::fprintf(stderr, "serdp_stereo: %s\n", e.what());
    const std::string w = e.what();
    return w.find("create") != std::string::npos || w.find("write") != std::string::npos ? exit_code::kCantCreate
                                                                                         : exit_code::kNoInput;
  } catch (const serdp::Error& e) {
    std::fprintf(stderr, "serdp_stereo: %s\n", e.what());
    return exit_code::kDataError;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "serdp_stereo: %s\n", e.what());
    return exit_code::kFailure;
  }
  return exit_code::kOk;
}

}  // namespace

int main(int argc, char** argv) { return Run(argc, argv); }
