#pragma once
// Oculus pings as polar images for the occupancy update.
#include "fusion/sonar_fusion.h"
#include "oculus/ping.h"

namespace serdp::fusion {

// M1200d elevation apertures: about 12 degrees at 2.1 MHz, 20 degrees at 1.2 MHz.
double ElevationApertureFor(const oculus::PingView& ping);

// Samples as stored (8/16/32-bit; the undocumented per-row gain prefix is not applied), bearings
// in radians, the ping's range resolution. elevation_aperture <= 0 picks ElevationApertureFor.
PolarSonarImage ToPolarImage(const oculus::PingView& ping, double elevation_aperture = 0);

}  // namespace serdp::fusion
