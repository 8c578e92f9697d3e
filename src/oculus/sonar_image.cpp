#include "oculus/sonar_image.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/error.h"

namespace serdp::oculus {

namespace {
// As PingView::bearing_rad, so both give the same doubles.
double CentiDegToRad(double c) { return c * 0.01 * std::numbers::pi / 180.0; }
}  // namespace

double SonarImage::BearingOfCol(double col) const {
  const int n = static_cast<int>(bearings.size());
  if (n == 0) return 0;
  if (n == 1) return bearings[0];
  col = std::clamp(col, 0.0, static_cast<double>(n - 1));
  const int i0 = std::min(static_cast<int>(std::floor(col)), n - 2);
  const double f = col - i0;
  return bearings[static_cast<size_t>(i0)] * (1 - f) + bearings[static_cast<size_t>(i0 + 1)] * f;
}

std::vector<int16_t> SonarImage::BearingsCentiDeg() const {
  std::vector<int16_t> out(bearings.size());
  for (size_t i = 0; i < bearings.size(); ++i)
    out[i] = static_cast<int16_t>(std::lround(bearings[i] * 18000.0 / std::numbers::pi));
  return out;
}

cv::Mat SonarImage::Mat() const {
  // cv::Mat has no const view; the header is returned as const data to the callers.
  return cv::Mat(n_ranges, n_beams, CV_32FC1, const_cast<float*>(intensity.data()));
}

void SonarImage::Validate() const {
  SERDP_CHECK_ARG(n_ranges > 0 && n_beams > 0, "sonar image: n_ranges ", n_ranges, ", n_beams ", n_beams,
                  " must be > 0");
  SERDP_CHECK_ARG(bearings.size() == static_cast<size_t>(n_beams), "sonar image has ", bearings.size(),
                  " bearings for ", n_beams, " beams");
  SERDP_CHECK_ARG(intensity.size() == static_cast<size_t>(n_ranges) * static_cast<size_t>(n_beams), "sonar image has ",
                  intensity.size(), " samples, expected ", n_ranges, "x", n_beams);
  SERDP_CHECK_ARG(gains.empty() || gains.size() == static_cast<size_t>(n_ranges), "sonar image has ", gains.size(),
                  " gains for ", n_ranges, " rows");
  SERDP_CHECK_ARG(range_resolution > 0 && std::isfinite(range_resolution),
                  "sonar range resolution must be positive, got ", range_resolution);
  for (size_t i = 1; i < bearings.size(); ++i)
    SERDP_CHECK_ARG(bearings[i] > bearings[i - 1], "sonar bearings must be strictly ascending (beam ", i, ")");
}

std::vector<double> BearingsFromCentiDeg(const std::vector<int16_t>& centideg) {
  std::vector<double> out(centideg.size());
  for (size_t i = 0; i < centideg.size(); ++i) out[i] = CentiDegToRad(centideg[i]);
  return out;
}

SonarImage ToSonarImage(const PingView& ping) {
  SonarImage img;
  img.n_ranges = ping.n_ranges();
  img.n_beams = ping.n_beams();
  img.range_resolution = ping.range_resolution();
  img.speed_of_sound = ping.speed_of_sound();
  img.frequency = ping.frequency();
  // The ping's frequency tells the mode even when the echoed masterMode is odd (flexi).
  img.elevation_aperture = ping.frequency() > 0
                               ? ApertureOfFrequency(ping.frequency()).ElevationRad()
                               : Aperture(static_cast<FreqMode>(ping.fire().master_mode)).ElevationRad();
  img.bearings.resize(static_cast<size_t>(img.n_beams));
  for (int b = 0; b < img.n_beams; ++b) img.bearings[static_cast<size_t>(b)] = ping.bearing_rad(b);
  img.intensity.resize(static_cast<size_t>(img.n_ranges) * img.n_beams);
  for (int r = 0; r < img.n_ranges; ++r)
    for (int b = 0; b < img.n_beams; ++b) img.at(r, b) = static_cast<float>(ping.sample(r, b));
  if (ping.has_gains()) {
    img.gains.resize(static_cast<size_t>(img.n_ranges));
    for (int r = 0; r < img.n_ranges; ++r) img.gains[static_cast<size_t>(r)] = ping.gain(r);
  }
  return img;
}

}  // namespace serdp::oculus
