#pragma once
// A scale check that needs no ground truth: the sonar measures range metrically (time of flight
// at a known sound speed), independent of the stereo baseline and focal length that set the
// SLAM's scale. Per ping and per group of beams, the first acoustic return is compared with the
// range to the nearest map point inside that group's fan (bearing span x elevation aperture),
// in the sonar frame of the SLAM pose. A map that is s times too large gives a median ratio
// sonar / map near 1 / s. Catches what the cameras cannot see themselves: a wrong baseline or
// focal length in the calibration, a capped disparity range (docs/fusion.md, "Scale check").
#include <Eigen/Geometry>

#include <cstdint>
#include <string>
#include <vector>

#include "fusion/sonar_fusion.h"
#include "oculus/sonar_image.h"

namespace serdp::fusion {

struct ScaleCheckOptions {
  int beams_per_group = 4;  // ~1 deg at 256 beams over 60 deg
  double min_range = 0.2;   // m; nearer returns and map points are ignored (near field)
  // A beam's range = the first bin at or above this fraction of its strongest return (its
  // leading edge). Measured on the sim tank, correct calibration: 1.0 (the peak) gives a median
  // ratio of 1.052, 0.5 1.010, 0.25 1.005.
  double edge_fraction = 0.25;
  // A group's map range is its k-th nearest map point, not the nearest: a lone point in front
  // of the surface (depth noise of a dense map) must not set it. Demo orbit with dense keyframe
  // maps: k 1 gives a median ratio of 1.046 (a false warning), k 3 see docs/fusion.md.
  int map_rank = 3;
  int min_groups = 100;          // fewer comparisons than this: no verdict
  double warn_deviation = 0.03;  // |median - 1| above this: warn
  size_t max_map_points = 60000;
  void Validate() const;
};

struct ScaleCheck {
  int64_t pings = 0, groups = 0;  // pings compared, beam groups with both a return and map points
  double ratio_median = 0, ratio_q25 = 0, ratio_q75 = 0;  // sonar range / map range (0 = none)
  bool valid = false;                                     // groups >= min_groups
  bool ok = true;                                         // !valid, or |median - 1| <= warn_deviation
  // {"pings", "groups", "ratio_median", "ratio_q25", "ratio_q75", "valid", "ok"}
  std::string Json() const;
  std::string Warning() const;  // empty when ok
};

class SonarScaleCheck {
 public:
  // world_points: the SLAM map (world frame of the poses given to AddPing); subsampled to
  // max_map_points.
  SonarScaleCheck(const std::vector<Eigen::Vector3f>& world_points, const ScaleCheckOptions& options = {});
  void AddPing(const Eigen::Isometry3d& world_from_sonar, const oculus::SonarImage& image,
               const BeamDetections& detections);
  ScaleCheck Result() const;

 private:
  ScaleCheckOptions opt_;
  std::vector<Eigen::Vector3f> points_;
  std::vector<double> ratios_;
  int64_t pings_ = 0;
};

}  // namespace serdp::fusion
