#include "eval/report.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/error.h"
#include "core/json.h"
#include "eval/metrics.h"
#include "eval/pose_track.h"

namespace serdp::eval {
namespace {

std::string StatsJson(const ErrorStatistics& s) {
  std::ostringstream o;
  o << "{\"count\": " << s.count << ", \"rmse\": " << JsonNumber(s.rmse) << ", \"mean\": " << JsonNumber(s.mean)
    << ", \"median\": " << JsonNumber(s.median) << ", \"std\": " << JsonNumber(s.std)
    << ", \"min\": " << JsonNumber(s.min) << ", \"max\": " << JsonNumber(s.max) << "}";
  return o.str();
}

double PathLength(const PoseTrack& t) {
  double l = 0;
  for (size_t i = 1; i < t.size(); ++i) l += (t.Position(i) - t.Position(i - 1)).norm();
  return l;
}

}  // namespace

TrajectoryReport EvaluateTrajectory(const std::filesystem::path& gt_path, const Trajectory& estimate) {
  const PoseTrack gt = ReadPoseTrack(gt_path);
  const PoseTrack est = PoseTrack::FromTrajectory(estimate);
  TrajectoryReport rep;
  try {
    ApeOptions se3;
    se3.align = AlignMode::kSe3;
    const ApeResult a = ComputeApe(gt, est, se3);
    ApeOptions sim3 = se3;
    sim3.align = AlignMode::kSim3;
    const ApeResult b = ComputeApe(gt, est, sim3);
    RpeOptions ro;
    ro.delta = 1;
    ro.unit = DeltaUnit::kFrames;
    const RpeResult r = ComputeRpe(gt, est, ro);
    const double gt_len = PathLength(a.reference), est_len = PathLength(a.estimate);
    const double ratio = gt_len > 0 ? est_len / gt_len : NAN;
    std::ostringstream o;
    o << "{\"gt\": " << JsonString(gt_path.string()) << ", \"pairs\": " << a.stats.count
      << ", \"ate_se3\": " << StatsJson(a.stats) << ", \"ate_sim3\": " << StatsJson(b.stats)
      << ", \"sim3_scale\": " << JsonNumber(b.alignment.s) << ", \"rpe_1frame\": " << StatsJson(r.stats)
      << ", \"gt_path_length_m\": " << JsonNumber(gt_len) << ", \"est_path_length_m\": " << JsonNumber(est_len)
      << ", \"path_length_ratio\": " << JsonNumber(ratio) << "}";
    char line[256];
    std::snprintf(line, sizeof line, "ate_se3_rmse %.6f m, sim3_scale %.6f, rpe_rmse %.6f m, path_ratio %.6f",
                  a.stats.rmse, b.alignment.s, r.stats.rmse, ratio);
    rep.ok = true;
    rep.json = o.str();
    rep.summary = line;
  } catch (const Error& e) {
    rep.error = e.what();
    rep.json = "{\"gt\": " + JsonString(gt_path.string()) + ", \"poses\": " + std::to_string(estimate.size()) +
               ", \"error\": " + JsonString(rep.error) + "}";
    rep.summary = "not evaluated: " + rep.error;
  }
  return rep;
}

}  // namespace serdp::eval
