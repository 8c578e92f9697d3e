#pragma once
// The one polar sonar image of the project and the Oculus M1200d aperture table. Ping sources
// (simulator, sim tank) render it, calibration and fusion read it; the wire format is oculus/ping.h
// (ToSonarImage converts).
//
// Layout (the Oculus / sonar_image_proc one): rows = range bins, nearest first; columns = beams,
// beam 0 = most negative (port) bearing. Row i lies at range_start + i * range_resolution.
#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

#include "oculus/messages.h"
#include "oculus/ping.h"

namespace serdp::oculus {

// Apertures and beams of one M1200d frequency mode (full angles).
struct ApertureTable {
  double frequency_hz;
  double horizontal_deg;  // fan width
  double elevation_deg;   // vertical aperture
  double beam_width_deg;
  constexpr double ElevationRad() const { return elevation_deg * 3.14159265358979323846 / 180.0; }
};
inline constexpr ApertureTable kLowFrequencyAperture{1.2e6, 130.0, 20.0, 0.6};  // masterMode 1
inline constexpr ApertureTable kHighFrequencyAperture{2.1e6, 60.0, 12.0, 0.4};  // masterMode 2
// kFlexi reports like the high-frequency mode.
constexpr const ApertureTable& Aperture(FreqMode mode) {
  return mode == FreqMode::kLowFrequency ? kLowFrequencyAperture : kHighFrequencyAperture;
}
// The mode a ping's frequency tells (below 1.6 MHz: low), for pings whose masterMode is odd.
constexpr const ApertureTable& ApertureOfFrequency(double frequency_hz) {
  return frequency_hz > 0 && frequency_hz < 1.6e6 ? kLowFrequencyAperture : kHighFrequencyAperture;
}
// Elevation (vertical) aperture in radians: 20 deg at 1.2 MHz, 12 deg at 2.1 MHz.
inline double ElevationAperture(FreqMode mode) { return Aperture(mode).ElevationRad(); }

struct SonarImage {
  int n_ranges = 0;               // rows
  int n_beams = 0;                // columns
  std::vector<double> bearings;   // radians per beam, strictly ascending, + to starboard
  double range_resolution = 0;    // metres per row
  double range_start = 0;         // metres at row 0 (0: bin starts, as the Oculus reports)
  double speed_of_sound = 1500;   // m/s used for the ranges
  double frequency = 2.1e6;       // Hz
  double elevation_aperture = 0;  // radians, full angle; 0 = not given (see ElevationApertureOrTable)
  // n_ranges * n_beams, row-major, any linear scale (ping sources: 0..1, what the server
  // quantizes; pings read back: the samples as stored).
  std::vector<float> intensity;
  // Optional per-row gain (sent when the client asks for gains; empty = all 1).
  std::vector<uint32_t> gains;

  float& at(int r, int b) { return intensity[static_cast<size_t>(r) * n_beams + b]; }
  float at(int r, int b) const { return intensity[static_cast<size_t>(r) * n_beams + b]; }
  double RangeOfRow(double row) const { return range_start + row * range_resolution; }
  double MaxRange() const { return RangeOfRow(n_ranges - 1); }  // range of the last row
  // Bearing at a fractional column, linear between beams (clamped to the first/last beam).
  double BearingOfCol(double col) const;
  // Bearings in the wire's 0.01 degree units.
  std::vector<int16_t> BearingsCentiDeg() const;
  double ElevationApertureOrTable() const {
    return elevation_aperture > 0 ? elevation_aperture : ApertureOfFrequency(frequency).ElevationRad();
  }
  // The intensities as a CV_32FC1 n_ranges x n_beams header over `intensity` (no copy).
  cv::Mat Mat() const;
  // InvalidArgument if sizes disagree, bearings are not ascending, resolution <= 0.
  void Validate() const;
};

// Bearings from the wire's 0.01 degree units.
std::vector<double> BearingsFromCentiDeg(const std::vector<int16_t>& centideg);

// A ping as a polar image: the samples as stored (8/16/32-bit; the undocumented per-row gain
// prefix is kept in `gains`, not applied), bearings in radians, range_start 0 (bin starts), the
// ping's speed of sound and frequency, the elevation aperture of the ping's mode (by its
// frequency, else its masterMode).
SonarImage ToSonarImage(const PingView& ping);

}  // namespace serdp::oculus
