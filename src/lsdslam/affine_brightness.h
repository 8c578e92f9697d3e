#pragma once
// Affine brightness (I_new ~ a * I_ref + b) from the accumulated intensity moments of one
// tracking evaluation; shared by the fast and the reference SE(3) tracker.
#include <cmath>

namespace serdp::lsdslam::detail {

// Sums needs members sw, sx, sy, sxx, syy (weight, sums and squared sums of reference x and
// new y intensities). Leaves a, b unchanged when there is too little or flat support.
template <class Sums>
void UpdateAffineBrightness(const Sums& s, float* a, float* b) {
  if (s.sw <= 10) return;
  // Ratio of standard deviations: unlike the regression slope it is not diluted by residual
  // misregistration.
  const double mx = s.sx / s.sw, my = s.sy / s.sw;
  const double vx = s.sxx / s.sw - mx * mx, vy = s.syy / s.sw - my * my;
  if (vx > 1e-6 && vy > 1e-6) {
    *a = static_cast<float>(std::sqrt(vy / vx));
    *b = static_cast<float>(my - *a * mx);
  }
}

}  // namespace serdp::lsdslam::detail
