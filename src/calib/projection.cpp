#include "calib/projection.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <queue>

#include "core/error.h"
#include "core/yaml.h"

namespace serdp::calib {

void ProjectionOptions::Validate() const {
  SERDP_CHECK_ARG(min_range_m >= 0 && max_range_m > min_range_m, "projection range limits must satisfy 0 <= min < max");
  SERDP_CHECK_ARG(elevation_aperture_rad > 0 && elevation_aperture_rad < M_PI,
                  "elevation aperture must be in (0, 180) deg");
}

void ProjectionOptions::Describe(YamlWriter& y) const {
  y.Field("min_range_m", min_range_m);
  y.Field("max_range_m", max_range_m);
  y.Field("threshold", threshold);
  y.Field("elevation_aperture_rad", elevation_aperture_rad);
  y.Field("keep_outside_image", keep_outside_image);
}

void ReflectorSearchOptions::Validate() const {
  SERDP_CHECK_ARG(range_window_m > 0, "reflector range window must be positive");
  SERDP_CHECK_ARG(peak_fraction > 0 && peak_fraction < 1, "peak_fraction must be in (0, 1)");
  SERDP_CHECK_ARG(min_contrast >= 1, "min_contrast must be >= 1");
  SERDP_CHECK_ARG(smooth_rows >= 1 && smooth_cols >= 1 && smooth_rows % 2 == 1 && smooth_cols % 2 == 1,
                  "reflector smoothing window must be odd (rows ", smooth_rows, ", cols ", smooth_cols, ")");
  SERDP_CHECK_ARG(min_range_m >= 0, "min_range_m must be >= 0");
}

void ReflectorSearchOptions::Describe(YamlWriter& y) const {
  y.Field("expected_range_m", expected_range_m);
  y.Field("range_window_m", range_window_m);
  y.Field("min_range_m", min_range_m);
  y.Field("expected_bearing_rad", expected_bearing_rad);
  y.Field("bearing_window_rad", bearing_window_rad);
  y.Field("peak_fraction", peak_fraction);
  y.Field("min_contrast", min_contrast);
  y.Field("subcell", subcell == SubCellMethod::kCentroid ? "centroid" : "gaussian_peak");
  y.Field("smooth_rows", smooth_rows);
  y.Field("smooth_cols", smooth_cols);
}

std::optional<Eigen::Vector2d> ProjectSonarPoint(const SonarPolar& p, const CameraIntrinsics& cam,
                                                 const SonarExtrinsic& extrinsic) {
  const Eigen::Vector3d xc = extrinsic.ToCamera(SonarPolarToCartesian(p));
  if (xc.z() <= 1e-6) return std::nullopt;
  return cam.Project(xc);
}

namespace {
bool Inside(const Eigen::Vector2d& px, const CameraIntrinsics& cam) {
  return px.x() >= 0 && px.y() >= 0 && px.x() < cam.width && px.y() < cam.height;
}
}  // namespace

std::vector<ProjectedReturn> ProjectSonarReturns(const SonarImage& sonar, const CameraIntrinsics& cam,
                                                 const SonarExtrinsic& extrinsic, const ProjectionOptions& options) {
  sonar.Validate();
  options.Validate();
  cam.Validate();
  const cv::Mat f = sonar.Mat();
  const double half = options.elevation_aperture_rad / 2;
  std::vector<ProjectedReturn> out;
  for (int row = 0; row < f.rows; ++row) {
    const double range = sonar.RangeOfRow(row);
    if (range < options.min_range_m || range > options.max_range_m || range <= 0) continue;
    const float* line = f.ptr<float>(row);
    for (int col = 0; col < f.cols; ++col) {
      if (line[col] < options.threshold) continue;
      ProjectedReturn r;
      r.range = range;
      r.bearing = sonar.bearings[static_cast<size_t>(col)];
      r.intensity = line[col];
      const auto c = ProjectSonarPoint({range, r.bearing, 0.0}, cam, extrinsic);
      if (!c || (!options.keep_outside_image && !Inside(*c, cam))) continue;
      r.centre = *c;
      if (const auto u = ProjectSonarPoint({range, r.bearing, half}, cam, extrinsic)) {
        r.upper = *u;
        r.upper_valid = true;
      }
      if (const auto l = ProjectSonarPoint({range, r.bearing, -half}, cam, extrinsic)) {
        r.lower = *l;
        r.lower_valid = true;
      }
      out.push_back(r);
    }
  }
  return out;
}

void DrawProjection(cv::Mat* bgr, const std::vector<ProjectedReturn>& returns, int radius) {
  SERDP_CHECK_ARG(bgr && !bgr->empty() && bgr->type() == CV_8UC3, "DrawProjection needs an 8-bit BGR image");
  auto pt = [](const Eigen::Vector2d& p) { return cv::Point(cvRound(p.x()), cvRound(p.y())); };
  for (const auto& r : returns) {
    if (r.upper_valid) cv::circle(*bgr, pt(r.upper), radius, cv::Scalar(255, 0, 0), cv::FILLED);
    if (r.lower_valid) cv::circle(*bgr, pt(r.lower), radius, cv::Scalar(0, 0, 255), cv::FILLED);
  }
  for (const auto& r : returns) cv::circle(*bgr, pt(r.centre), radius, cv::Scalar(255, 255, 255), cv::FILLED);
}

std::optional<ReflectorDetection> FindReflector(const SonarImage& sonar, const ReflectorSearchOptions& options) {
  sonar.Validate();
  options.Validate();
  cv::Mat f = sonar.Mat().clone();
  // Speckle is independent per cell, the reflector spans a few rows and beams: average first.
  if (options.smooth_rows > 1 || options.smooth_cols > 1) {
    cv::Mat sm;
    cv::blur(f, sm, cv::Size(std::max(1, options.smooth_cols), std::max(1, options.smooth_rows)), cv::Point(-1, -1),
             cv::BORDER_REPLICATE);
    f = sm;
  }
  auto row_of = [&](double range) { return (range - sonar.range_start) / sonar.range_resolution; };
  double lo = std::max(options.min_range_m, sonar.range_start), hi = sonar.RangeOfRow(f.rows - 1);
  if (options.expected_range_m > 0) {
    lo = std::max(lo, options.expected_range_m - options.range_window_m);
    hi = std::min(hi, options.expected_range_m + options.range_window_m);
  }
  const int r0 = std::max(0, static_cast<int>(std::ceil(row_of(lo))));
  const int r1 = std::min(f.rows - 1, static_cast<int>(std::floor(row_of(hi))));
  int c0 = 0, c1 = f.cols - 1;
  if (options.bearing_window_rad > 0) {
    c0 = f.cols;
    c1 = -1;
    for (int c = 0; c < f.cols; ++c)
      if (std::abs(sonar.bearings[static_cast<size_t>(c)] - options.expected_bearing_rad) <=
          options.bearing_window_rad) {
        c0 = std::min(c0, c);
        c1 = std::max(c1, c);
      }
  }
  if (r1 < r0 || c1 < c0) return std::nullopt;
  const cv::Mat roi = f(cv::Range(r0, r1 + 1), cv::Range(c0, c1 + 1));
  double peak = 0;
  cv::Point at;
  cv::minMaxLoc(roi, nullptr, &peak, nullptr, &at);
  at.y += r0;
  at.x += c0;
  std::vector<float> vals(roi.begin<float>(), roi.end<float>());
  std::nth_element(vals.begin(), vals.begin() + static_cast<long>(vals.size() / 2), vals.end());
  const double median = std::max(1e-6, static_cast<double>(vals[vals.size() / 2]));
  if (peak <= 0 || peak < options.min_contrast * median) return std::nullopt;
  // Flood fill the blob above peak_fraction * peak, intensity-weighted centroid.
  const float level = static_cast<float>(options.peak_fraction * peak);
  cv::Mat seen = cv::Mat::zeros(f.size(), CV_8U);
  std::queue<cv::Point> q;
  q.push(at);
  seen.at<uchar>(at) = 1;
  double sw = 0, srow = 0, scol = 0;
  int count = 0;
  while (!q.empty()) {
    const cv::Point p = q.front();
    q.pop();
    const double v = f.at<float>(p);
    sw += v;
    srow += v * p.y;
    scol += v * p.x;
    ++count;
    const cv::Point nb[4] = {{p.x + 1, p.y}, {p.x - 1, p.y}, {p.x, p.y + 1}, {p.x, p.y - 1}};
    for (const auto& n : nb) {
      if (n.x < c0 || n.y < r0 || n.x > c1 || n.y > r1 || seen.at<uchar>(n)) continue;
      seen.at<uchar>(n) = 1;
      if (f.at<float>(n) >= level) q.push(n);
    }
  }
  double row = srow / sw, col = scol / sw;
  if (options.subcell == SubCellMethod::kGaussianPeak) {
    // Three-point Gaussian fit through the peak cell and its neighbours, per axis: exact for a
    // Gaussian beam pattern (also after a power-law gain); the centroid stays where the peak is
    // clipped (saturated neighbours) or at the image border.
    auto fit = [&](float lo_v, float c_v, float hi_v, double* out) {
      if (!(lo_v > 0 && hi_v > 0 && c_v > lo_v && c_v > hi_v)) return;
      const double l = std::log(lo_v), c = std::log(c_v), h = std::log(hi_v);
      const double den = l - 2 * c + h;
      if (den >= 0) return;
      const double off = 0.5 * (l - h) / den;
      if (std::abs(off) <= 0.5) *out = off;
    };
    if (at.x > 0 && at.x < f.cols - 1) {
      double off = col - at.x;
      fit(f.at<float>(at.y, at.x - 1), f.at<float>(at), f.at<float>(at.y, at.x + 1), &off);
      col = at.x + off;
    }
    if (at.y > 0 && at.y < f.rows - 1) {
      double off = row - at.y;
      fit(f.at<float>(at.y - 1, at.x), f.at<float>(at), f.at<float>(at.y + 1, at.x), &off);
      row = at.y + off;
    }
  }
  ReflectorDetection d;
  d.range = sonar.RangeOfRow(row);
  d.bearing = sonar.BearingOfCol(col);
  d.peak = peak;
  d.pixels = count;
  return d;
}

}  // namespace serdp::calib
