#include "fusion/oculus_adapter.h"

#include <cmath>

namespace serdp::fusion {

double ElevationApertureFor(const oculus::PingView& ping) {
  // The ping's frequency tells the mode even when the echoed masterMode is odd (flexi).
  const bool low = ping.frequency() > 0
                       ? ping.frequency() < 1.6e6
                       : ping.fire().master_mode == static_cast<uint8_t>(oculus::FreqMode::kLowFrequency);
  return (low ? 20.0 : 12.0) * M_PI / 180.0;
}

PolarSonarImage ToPolarImage(const oculus::PingView& ping, double elevation_aperture) {
  PolarSonarImage img;
  img.n_ranges = ping.n_ranges();
  img.n_beams = ping.n_beams();
  img.range_resolution = ping.range_resolution();
  img.elevation_aperture = elevation_aperture > 0 ? elevation_aperture : ElevationApertureFor(ping);
  img.bearings.resize(img.n_beams);
  for (int b = 0; b < img.n_beams; ++b) img.bearings[b] = ping.bearing_rad(b);
  img.intensity.resize(static_cast<size_t>(img.n_ranges) * img.n_beams);
  for (int r = 0; r < img.n_ranges; ++r)
    for (int b = 0; b < img.n_beams; ++b)
      img.intensity[static_cast<size_t>(r) * img.n_beams + b] = static_cast<float>(ping.sample(r, b));
  return img;
}

}  // namespace serdp::fusion
