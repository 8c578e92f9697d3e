#pragma once
// PNG plots of an APE result in the style of the project report's Figures 6.10-6.14,
// drawn with OpenCV (no Python): X-Y projection (optionally with the gantry circle),
// X/Y/Z vs time, X/Y/Z errors vs time, roll/pitch/yaw vs time.
#include <filesystem>
#include <string>
#include <vector>

#include "eval/metrics.h"

namespace serdp {
class YamlWriter;
}

namespace serdp::eval {

struct PlotOptions {
  int width = 1200;  // pixels per figure
  int height = 900;
  double circle_radius = 0;  // metres; > 0 draws a circle in the X-Y plot
  bool circle_center_given = false;
  double circle_cx = 0, circle_cy = 0;  // default: least-squares circle centre of the reference
  std::string reference_name = "reference";
  std::string estimate_name = "estimate";
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};

// Writes xy.png, xyz.png, xyz_error.png, rpy.png into dir (created if missing) and returns
// their paths. Throws IoError when a file cannot be written.
std::vector<std::filesystem::path> WriteApePlots(const std::filesystem::path& dir, const ApeResult& result,
                                                 const PlotOptions& options = {});

// Roll (x), pitch (y), yaw (z) in radians of R = Rz(yaw) Ry(pitch) Rx(roll).
Eigen::Vector3d RollPitchYaw(const Eigen::Matrix3d& R);

}  // namespace serdp::eval
