#include "lsdslam/stereo/sgm.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/yaml.h"
#include "lsdslam/stereo/census.h"
#include "lsdslam/stereo/sgm_kernel.h"

namespace serdp::lsdslam::stereo {
namespace {

using detail::kCensusRx;
using detail::kCensusRy;
using sgm_detail::kFar;
using sgm_detail::WtaPixel;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr std::uint8_t kInvalidCost = 127;  // d beyond the right image: never preferred

cv::Mat ToGrey(const cv::Mat& img, const char* which) {
  SERDP_CHECK_ARG(!img.empty(), which, " image is empty");
  SERDP_CHECK_ARG(img.depth() == CV_8U && (img.channels() == 1 || img.channels() == 3), which,
                  " image must be 8-bit grey or BGR, got type ", img.type());
  if (img.channels() == 1) return img.isContinuous() ? img : img.clone();
  cv::Mat g;
  cv::cvtColor(img, g, cv::COLOR_BGR2GRAY);
  return g;
}

bool HaveAvx2() {
  static const bool avx2 = [] {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") != 0;
#else
    return false;
#endif
  }();
  return avx2;
}

}  // namespace

bool SgmUsesAvx2() { return HaveAvx2(); }

void SgmOptions::Validate() const {
  SERDP_CHECK_ARG(max_disparity >= 3 && max_disparity <= 1024, "SGM max_disparity must be in 3..1024, got ",
                  max_disparity);
  SERDP_CHECK_ARG(p1 >= 0 && p2 >= p1 && p2 <= 1000, "SGM needs 0 <= P1 <= P2 <= 1000, got ", p1, ", ", p2);
  SERDP_CHECK_ARG(p2_grad >= 0, "SGM p2_grad must be >= 0");
  SERDP_CHECK_ARG(uniqueness >= 0 && uniqueness < 1, "SGM uniqueness must be in [0, 1)");
  SERDP_CHECK_ARG(speckle_window >= 0 && speckle_range >= 0, "SGM speckle settings must be >= 0");
}

void SgmOptions::Describe(YamlWriter& y) const {
  y.Field("max_disparity", max_disparity);
  y.Field("p1", p1);
  y.Field("p2", p2);
  y.Field("p2_grad", p2_grad);
  y.Field("uniqueness", uniqueness);
  y.Field("max_lr_diff", max_lr_diff);
  y.Field("speckle_window", speckle_window);
  y.Field("speckle_range", speckle_range);
}

double SgmDisparityBytes(cv::Size size, const SgmOptions& o) {
  const double px = static_cast<double>(size.width) * size.height;
  const double dp = (o.max_disparity + 15) / 16 * 16;
  // cost (1 B) and two pass sums (2 B each) per pixel and disparity; census, results.
  return px * dp * 5 + px * (2 * 8 + 3 * 4 + 10);
}

DisparityMap ComputeSgmDisparity(const cv::Mat& left_in, const cv::Mat& right_in, const SgmOptions& o) {
  o.Validate();
  const cv::Mat left = ToGrey(left_in, "left"), right = ToGrey(right_in, "right");
  SERDP_CHECK_ARG(left.size() == right.size(), "left and right sizes differ: ", left.cols, "x", left.rows, " vs ",
                  right.cols, "x", right.rows);
  const int w = left.cols, h = left.rows, nd = o.max_disparity;
  SERDP_CHECK_ARG(w >= nd + 2 * kCensusRx + 2 && h > 2 * kCensusRy + 2, "the ", w, "x", h,
                  " pair is too small for SGM with max_disparity ", nd);
  const int dp = (nd + 15) / 16 * 16;
  const cv::Mat cl = detail::Census(left), cr = detail::Census(right);
  const size_t n = static_cast<size_t>(w) * h;
  std::vector<std::uint8_t> cost(n * dp);
  tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const auto& range) {
    for (int y = range.begin(); y != range.end(); ++y) {
      const auto* L = cl.ptr<std::uint64_t>(y);
      const auto* R = cr.ptr<std::uint64_t>(y);
      for (int x = 0; x < w; ++x) {
        std::uint8_t* c = cost.data() + (static_cast<size_t>(y) * w + x) * dp;
        const int d_end = std::clamp(x - kCensusRx + 1, 0, nd);
        for (int d = 0; d < d_end; ++d) c[d] = static_cast<std::uint8_t>(__builtin_popcountll(L[x] ^ R[x - d]));
        std::fill(c + d_end, c + dp, kInvalidCost);
      }
    }
  });
  sgm_detail::Volume v;
  v.cost = cost.data();
  v.w = w;
  v.h = h;
  v.dp = dp;
  v.p1 = o.p1;
  v.p2 = o.p2;
  v.p2_grad = o.p2_grad;
  v.guide = left.ptr<std::uint8_t>(0);
  std::vector<std::int16_t> fwd(n * dp), bwd(n * dp);
  const bool avx2 = HaveAvx2();
  auto pass = [&](bool forward) {
    (avx2 ? sgm_detail::avx2::AggregatePass : sgm_detail::sse2::AggregatePass)(v, forward,
                                                                              forward ? fwd.data() : bwd.data());
  };
  tbb::parallel_invoke([&] { pass(true); }, [&] { pass(false); });
  std::vector<WtaPixel> wta(n);
  tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const auto& range) {
    for (int y = range.begin(); y != range.end(); ++y) {
      const size_t off = static_cast<size_t>(y) * w;
      (avx2 ? sgm_detail::avx2::WtaRow : sgm_detail::sse2::WtaRow)(fwd.data() + off * dp, bwd.data() + off * dp, w,
                                                                    dp, nd, kCensusRx, wta.data() + off);
    }
  });
  std::vector<std::int16_t>().swap(fwd);
  std::vector<std::int16_t>().swap(bwd);

  DisparityMap out;
  cv::Mat disp16(left.size(), CV_16S, cv::Scalar(-16));
  out.confidence = cv::Mat::zeros(left.size(), CV_32F);
  out.sigma.create(left.size(), CV_32F);
  out.sigma.setTo(kNaN);
  std::atomic<size_t> limit_searched{0}, limit_hits{0};
  tbb::parallel_for(tbb::blocked_range<int>(kCensusRy, h - kCensusRy), [&](const auto& range) {
    std::vector<std::int16_t> right_cost(static_cast<size_t>(w)), right_d(static_cast<size_t>(w));
    size_t searched = 0, hits = 0;
    for (int y = range.begin(); y != range.end(); ++y) {
      const WtaPixel* r = wta.data() + static_cast<size_t>(y) * w;
      // The right view's disparity: of the left pixels landing on a right pixel, the cheapest.
      std::fill(right_cost.begin(), right_cost.end(), kFar);
      std::fill(right_d.begin(), right_d.end(), std::int16_t{-1});
      for (int x = kCensusRx; x < w - kCensusRx; ++x) {
        if (r[x].d < 0) continue;
        const int xr = x - r[x].d;
        if (r[x].best < right_cost[static_cast<size_t>(xr)]) right_cost[static_cast<size_t>(xr)] = r[x].best,
                                                          right_d[static_cast<size_t>(xr)] = r[x].d;
      }
      std::int16_t* d16 = disp16.ptr<std::int16_t>(y);
      float* conf = out.confidence.ptr<float>(y);
      float* sig = out.sigma.ptr<float>(y);
      for (int x = kCensusRx; x < w - kCensusRx; ++x) {
        const WtaPixel& p = r[x];
        if (p.d < 0) continue;
        if (x - kCensusRx + 1 >= nd) {
          ++searched;
          hits += p.d >= nd - 2;
        }
        if (p.second < kFar && static_cast<float>(p.second) * (1 - o.uniqueness) < static_cast<float>(p.best))
          continue;
        if (o.max_lr_diff >= 0) {
          const int rd = right_d[static_cast<size_t>(x - p.d)];
          if (rd >= 0 && std::abs(rd - p.d) > o.max_lr_diff) continue;
        }
        float sub = 0, curv = 0;
        if (p.left < kFar && p.right < kFar) {
          curv = static_cast<float>(p.left + p.right - 2 * p.best);
          sub = std::clamp(static_cast<float>(p.left - p.right) / (2 * std::max(curv, 1.0f)), -0.5f, 0.5f);
        }
        const float d = static_cast<float>(p.d) + sub;
        d16[x] = static_cast<std::int16_t>(std::lround(16 * d));
        const float margin = p.second < kFar ? static_cast<float>(p.second - p.best) / std::max<float>(p.second, 1)
                                             : 1.0f;
        conf[x] = std::min(1.0f, margin / 0.4f);
        // Provisional: calibrated on the simulator (docs/stereo.md).
        sig[x] = 0.5f / std::max(0.05f, conf[x]);
      }
    }
    limit_searched += searched;
    limit_hits += hits;
  });
  if (o.speckle_window > 0)
    cv::filterSpeckles(disp16, -16, o.speckle_window, static_cast<double>(std::lround(16 * o.speckle_range)));
  out.disparity.create(left.size(), CV_32F);
  for (int y = 0; y < h; ++y) {
    const std::int16_t* d16 = disp16.ptr<std::int16_t>(y);
    float* d = out.disparity.ptr<float>(y);
    float* conf = out.confidence.ptr<float>(y);
    float* sig = out.sigma.ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      if (d16[x] >= 0) {
        d[x] = static_cast<float>(d16[x]) / 16.0f;
      } else {
        d[x] = kNaN;
        conf[x] = 0;
        sig[x] = kNaN;
      }
    }
  }
  out.limit_searched = limit_searched;
  out.limit_hits = limit_hits;
  return out;
}

}  // namespace serdp::lsdslam::stereo
