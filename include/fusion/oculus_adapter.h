#pragma once
// Oculus pings as polar images for the occupancy update.
#include "oculus/ping.h"
#include "oculus/sonar_image.h"

namespace serdp::fusion {

// oculus::ToSonarImage (samples as stored, bearings in radians, the elevation aperture of
// the ping's mode), with elevation_aperture > 0 overriding the aperture.
oculus::SonarImage ToPolarImage(const oculus::PingView& ping, double elevation_aperture = 0);

}  // namespace serdp::fusion
