#include "lsdslam/stereo/depth.h"

#include <cmath>
#include <limits>

#include "core/error.h"

namespace serdp::lsdslam::stereo {

void StereoDepthModel::Validate() const {
  SERDP_CHECK_ARG(focal_px > 0 && baseline_m > 0, "depth model needs focal_px > 0 and baseline_m > 0, got ", focal_px,
                  " px and ", baseline_m, " m");
  SERDP_CHECK_ARG(sigma_d_px > 0, "depth model sigma_d_px must be > 0");
  SERDP_CHECK_ARG(min_confidence > 0 && min_confidence <= 1, "depth model min_confidence must be in (0, 1]");
}

double StereoDepthModel::SigmaInverseDepth(float confidence) const {
  const double c = std::max(min_confidence, std::min(1.0, static_cast<double>(confidence)));
  return sigma_d_px / (focal_px * baseline_m) / c;
}

InverseDepthMap DisparityToInverseDepth(const DisparityMap& disp, const StereoDepthModel& m) {
  m.Validate();
  SERDP_CHECK_ARG(disp.disparity.type() == CV_32F, "disparity must be CV_32F");
  SERDP_CHECK_ARG(disp.confidence.empty() || disp.confidence.size() == disp.disparity.size(),
                  "confidence size differs from disparity");
  SERDP_CHECK_ARG(disp.sigma.empty() || (disp.sigma.size() == disp.disparity.size() && disp.sigma.type() == CV_32F),
                  "sigma must be CV_32F of the disparity's size");
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  InverseDepthMap out;
  out.idepth.create(disp.disparity.size(), CV_32F);
  out.variance.create(disp.disparity.size(), CV_32F);
  const double fb = m.focal_px * m.baseline_m;
  for (int y = 0; y < disp.disparity.rows; ++y) {
    const float* d = disp.disparity.ptr<float>(y);
    const float* c = disp.confidence.empty() ? nullptr : disp.confidence.ptr<float>(y);
    const float* sd = disp.sigma.empty() ? nullptr : disp.sigma.ptr<float>(y);
    float* rho = out.idepth.ptr<float>(y);
    float* var = out.variance.ptr<float>(y);
    for (int x = 0; x < disp.disparity.cols; ++x) {
      const double dd = static_cast<double>(d[x]) - m.doffs_px;
      if (!std::isfinite(dd) || dd <= 0) {
        rho[x] = var[x] = kNaN;
        continue;
      }
      // The matcher's own sigma where it gives one (the dense matcher), else the model's.
      const double s = sd && std::isfinite(sd[x]) && sd[x] > 0 ? sd[x] / (m.focal_px * m.baseline_m)
                                                               : m.SigmaInverseDepth(c ? c[x] : 1.0f);
      rho[x] = static_cast<float>(dd / fb);
      var[x] = static_cast<float>(s * s);
    }
  }
  return out;
}

}  // namespace serdp::lsdslam::stereo
