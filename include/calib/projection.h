#pragma once
// Sonar returns projected into the left camera image (seed report Figure 4.3): each
// (range, bearing) cell above a threshold is placed on the centre line of the vertical
// aperture (elevation 0), with the upper and lower aperture bounds drawn beside it.
// Also: locating the calibration reflector in a sonar image.
#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <limits>
#include <optional>
#include <vector>

#include "core/camera.h"
#include "core/sonar_geometry.h"
#include "oculus/sonar_image.h"

namespace serdp {
class YamlWriter;
}

namespace serdp::calib {

// The polar sonar image of oculus/sonar_image.h (rows = range bins, cols = beams).
using SonarImage = oculus::SonarImage;

struct ProjectionOptions {
  double min_range_m = 0;                                        // cells nearer are skipped
  double max_range_m = std::numeric_limits<double>::infinity();  // e.g. 0.9 m in Fig. 4.3
  double threshold = 128;                                        // intensity (image units), cells >= it are drawn
  double elevation_aperture_rad = oculus::kHighFrequencyAperture.ElevationRad();  // full vertical aperture
  bool keep_outside_image = false;  // keep points whose centre falls outside the image
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};

struct ProjectedReturn {
  double range = 0, bearing = 0, intensity = 0;
  Eigen::Vector2d centre{0, 0};                   // pixel at elevation 0
  Eigen::Vector2d upper{0, 0};                    // elevation +aperture/2 (up)
  Eigen::Vector2d lower{0, 0};                    // elevation -aperture/2
  bool upper_valid = false, lower_valid = false;  // bound in front of the camera
};

// Pixel of a sonar point in the left camera (with distortion); nullopt when behind the camera.
std::optional<Eigen::Vector2d> ProjectSonarPoint(const SonarPolar& p, const CameraIntrinsics& cam,
                                                 const SonarExtrinsic& extrinsic);

std::vector<ProjectedReturn> ProjectSonarReturns(const SonarImage& sonar, const CameraIntrinsics& cam,
                                                 const SonarExtrinsic& extrinsic, const ProjectionOptions& options);

// Draws the returns onto a BGR image: centre line white, upper bound blue, lower bound red.
void DrawProjection(cv::Mat* bgr, const std::vector<ProjectedReturn>& returns, int radius = 1);

// Sub-cell position of the reflector.
enum class SubCellMethod {
  kCentroid,      // intensity-weighted centroid of the blob
  kGaussianPeak,  // 3-point Gaussian fit through the peak per axis (centroid where clipped)
};

struct ReflectorSearchOptions {
  // Search window in range around an expected range (<= 0: whole image).
  double expected_range_m = 0;
  double range_window_m = 0.3;
  double min_range_m = 0.2;  // ignore the near-field ringing
  // Search window in bearing around an expected bearing (bearing_window_rad <= 0: all beams).
  double expected_bearing_rad = 0;
  double bearing_window_rad = 0;
  // The blob is the connected region around the peak above peak_fraction * peak.
  double peak_fraction = 0.5;
  // Peak must exceed this multiple of the median intensity of the searched area.
  double min_contrast = 4.0;
  // The centroid averages the speckle over the blob; measured better on simulated pings
  // (docs/calib.md). The Gaussian fit suits clean, unspeckled returns.
  SubCellMethod subcell = SubCellMethod::kCentroid;
  // Box average (odd rows x cols, 1 = none) before the search: suppresses single-cell speckle
  // peaks on the board's own return; about the reflector's spread (3 range bins, ~0.5 deg).
  int smooth_rows = 3;
  int smooth_cols = 5;
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};

struct ReflectorDetection {
  double range = 0, bearing = 0;  // sub-cell peak (ReflectorSearchOptions::subcell)
  double peak = 0;
  int pixels = 0;
};

// The strongest compact return (within the range window): nullopt when nothing stands out.
std::optional<ReflectorDetection> FindReflector(const SonarImage& sonar, const ReflectorSearchOptions& options);

}  // namespace serdp::calib
