#include "fusion/oculus_adapter.h"

namespace serdp::fusion {

oculus::SonarImage ToPolarImage(const oculus::PingView& ping, double elevation_aperture) {
  oculus::SonarImage img = oculus::ToSonarImage(ping);
  if (elevation_aperture > 0) img.elevation_aperture = elevation_aperture;
  return img;
}

}  // namespace serdp::fusion
