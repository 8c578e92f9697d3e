#include "fusion/scale_check.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "core/error.h"
#include "core/json.h"
#include "core/sonar_geometry.h"
#include "core/stats.h"

namespace serdp::fusion {
namespace {

// The beam's main echo, where it starts: the first bin at or above edge_fraction of the beam's
// strongest detected return (the nearest surface in the fan, as the map's nearest point). The first CFAR detection is
// often near-field ringing or a speckle of the water column, which the camera map has no surface for. -1 = no return.
int LeadingEdge(const oculus::SonarImage& img, const BeamDetections& det, int b, int min_bin, double edge_fraction) {
  int best = -1;
  float best_v = det.threshold;
  for (int r = std::max(0, min_bin); r < img.n_ranges; ++r)
    if (img.at(r, b) > best_v) best_v = img.at(best = r, b);
  if (best < 0) return -1;
  const float edge = static_cast<float>(edge_fraction) * best_v;
  for (int r = std::max(0, min_bin); r <= best; ++r)
    if (img.at(r, b) >= edge) return r;
  return best;
}

}  // namespace

void ScaleCheckOptions::Validate() const {
  SERDP_CHECK_ARG(beams_per_group >= 1, "ScaleCheckOptions.beams_per_group must be >= 1");
  SERDP_CHECK_ARG(std::isfinite(min_range) && min_range >= 0, "ScaleCheckOptions.min_range must be >= 0");
  SERDP_CHECK_ARG(edge_fraction > 0 && edge_fraction <= 1, "ScaleCheckOptions.edge_fraction must be in (0, 1]");
  SERDP_CHECK_ARG(min_groups >= 1, "ScaleCheckOptions.min_groups must be >= 1");
  SERDP_CHECK_ARG(std::isfinite(warn_deviation) && warn_deviation > 0, "ScaleCheckOptions.warn_deviation must be > 0");
  SERDP_CHECK_ARG(max_map_points >= 1, "ScaleCheckOptions.max_map_points must be >= 1");
  SERDP_CHECK_ARG(map_rank >= 1, "ScaleCheckOptions.map_rank must be >= 1");
}

std::string ScaleCheck::Json() const {
  std::ostringstream o;
  o << "{\"pings\": " << pings << ", \"groups\": " << groups << ", \"ratio_median\": " << JsonNumber(ratio_median)
    << ", \"ratio_q25\": " << JsonNumber(ratio_q25) << ", \"ratio_q75\": " << JsonNumber(ratio_q75)
    << ", \"valid\": " << (valid ? "true" : "false") << ", \"ok\": " << (ok ? "true" : "false") << "}";
  return o.str();
}

std::string ScaleCheck::Warning() const {
  if (ok) return {};
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "scale check: the sonar's ranges are %.3f x the map's (median of %lld beam groups in %lld pings): "
                "the map is about %.1f %% too %s; check the stereo baseline and focal length (calibration) and "
                "the disparity range",
                ratio_median, static_cast<long long>(groups), static_cast<long long>(pings),
                100.0 * std::abs(1.0 / ratio_median - 1.0), ratio_median < 1 ? "large" : "small");
  return buf;
}

SonarScaleCheck::SonarScaleCheck(const std::vector<Eigen::Vector3f>& world_points, const ScaleCheckOptions& options)
    : opt_(options) {
  opt_.Validate();
  const size_t step = std::max<size_t>(1, (world_points.size() + opt_.max_map_points - 1) / opt_.max_map_points);
  for (size_t i = 0; i < world_points.size(); i += step)
    if (world_points[i].allFinite()) points_.push_back(world_points[i]);
}

void SonarScaleCheck::AddPing(const Eigen::Isometry3d& world_from_sonar, const oculus::SonarImage& img,
                              const BeamDetections& det) {
  if (points_.empty() || img.n_beams < 2 || static_cast<int>(det.first_return.size()) != img.n_beams) return;
  const double half_elev = 0.5 * img.ElevationApertureOrTable();
  const double max_range = img.range_start + img.n_ranges * img.range_resolution;
  const double half_beam = 0.5 * (img.bearings.back() - img.bearings.front()) / (img.n_beams - 1);
  const int n_groups = (img.n_beams + opt_.beams_per_group - 1) / opt_.beams_per_group;
  // Per group the map_rank nearest ranges, ascending (the last is the group's map range).
  const size_t k = static_cast<size_t>(opt_.map_rank);
  std::vector<double> nearest(static_cast<size_t>(n_groups) * k, std::numeric_limits<double>::infinity());
  const Eigen::Isometry3f sonar_from_world = world_from_sonar.inverse().cast<float>();
  for (const auto& p : points_) {
    const Eigen::Vector3f q = sonar_from_world * p;
    const SonarPolar s = SonarCartesianToPolar(q.cast<double>());
    if (s.range < opt_.min_range || s.range > max_range || std::abs(s.elevation) > half_elev) continue;
    if (s.bearing < img.bearings.front() - half_beam || s.bearing > img.bearings.back() + half_beam) continue;
    const auto it = std::lower_bound(img.bearings.begin(), img.bearings.end(), s.bearing);
    int b = static_cast<int>(it - img.bearings.begin());
    if (b == img.n_beams || (b > 0 && s.bearing - img.bearings[b - 1] < img.bearings[b] - s.bearing)) --b;
    double* g = &nearest[static_cast<size_t>(b / opt_.beams_per_group) * k];
    if (s.range >= g[k - 1]) continue;
    size_t i = k - 1;
    for (; i > 0 && g[i - 1] > s.range; --i) g[i] = g[i - 1];
    g[i] = s.range;
  }
  const int min_bin = static_cast<int>(std::ceil((opt_.min_range - img.range_start) / img.range_resolution));
  bool any = false;
  for (int g = 0; g < n_groups; ++g) {
    const double map_range = nearest[static_cast<size_t>(g) * k + k - 1];
    if (!std::isfinite(map_range)) continue;
    double sonar = std::numeric_limits<double>::infinity();
    for (int b = g * opt_.beams_per_group; b < std::min(img.n_beams, (g + 1) * opt_.beams_per_group); ++b) {
      const int r = LeadingEdge(img, det, b, min_bin, opt_.edge_fraction);
      if (r < 0) continue;
      sonar = std::min(sonar, img.range_start + (r + 0.5) * img.range_resolution);
    }
    if (!std::isfinite(sonar)) continue;
    ratios_.push_back(sonar / map_range);
    any = true;
  }
  pings_ += any ? 1 : 0;
}

ScaleCheck SonarScaleCheck::Result() const {
  ScaleCheck c;
  c.pings = pings_;
  c.groups = static_cast<int64_t>(ratios_.size());
  if (ratios_.empty()) return c;
  c.ratio_q25 = Quantile(ratios_, 0.25);
  c.ratio_median = Quantile(ratios_, 0.5);
  c.ratio_q75 = Quantile(ratios_, 0.75);
  c.valid = c.groups >= opt_.min_groups;
  c.ok = !c.valid || std::abs(c.ratio_median - 1.0) <= opt_.warn_deviation;
  return c;
}

}  // namespace serdp::fusion
