#include "lsdslam/stereo/sgm.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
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

// Buffers reused across calls on the same thread: a fresh cost volume and pass sums would be
// zero-filled and page-faulted in on every call, which cost as much as the matching itself.
template <typename T>
struct Buffer {
  std::unique_ptr<T[]> data;
  size_t size = 0;
  T* Get(size_t n) {
    if (n > size) data.reset(new T[n]), size = n;  // uninitialised: every element is written before use
    return data.get();
  }
  void Release() { data.reset(), size = 0; }
};

struct Workspace {
  Buffer<std::uint8_t> cost;
  Buffer<std::int16_t> sum;
  Buffer<WtaPixel> wta;
  // Kept only while small enough to be worth keeping.
  void Trim(size_t keep_bytes) {
    if (cost.size * 3 > keep_bytes) cost.Release(), sum.Release(), wta.Release();
  }
};

}  // namespace

bool SgmUsesAvx2() { return HaveAvx2(); }

void SgmOptions::Validate() const {
  SERDP_CHECK_ARG(max_disparity >= 3 && max_disparity <= 1024, "SGM max_disparity must be in 3..1024, got ",
                  max_disparity);
  SERDP_CHECK_ARG(p1 >= 0 && p2 >= p1 && p2 <= 1000, "SGM needs 0 <= P1 <= P2 <= 1000, got ", p1, ", ", p2);
  SERDP_CHECK_ARG(p2_grad >= 0, "SGM p2_grad must be >= 0");
  SERDP_CHECK_ARG(uniqueness >= 0 && uniqueness < 1, "SGM uniqueness must be in [0, 1)");
  SERDP_CHECK_ARG(speckle_window >= 0 && speckle_range >= 0, "SGM speckle settings must be >= 0");
  SERDP_CHECK_ARG(paths == 3 || paths == 4 || paths == 8, "SGM paths must be 3, 4 or 8, got ", paths);
  SERDP_CHECK_ARG(stripe_overlap >= 0, "SGM stripe_overlap must be >= 0");
  SERDP_CHECK_ARG(max_volume_cells > 0, "SGM max_volume_cells must be > 0");
  SERDP_CHECK_ARG(sigma_d_px > 0 && std::isfinite(sigma_d_px), "SGM sigma_d_px must be > 0");
}

void SgmOptions::Describe(YamlWriter& y) const {
  y.Field("max_disparity", max_disparity);
  y.Field("p1", p1);
  y.Field("p2", p2);
  y.Field("p2_grad", p2_grad);
  y.Field("uniqueness", uniqueness);
  y.Field("max_lr_diff", max_lr_diff);
  y.Field("paths", paths);
  y.Field("stripe_overlap", stripe_overlap);
  y.Field("speckle_window", speckle_window);
  y.Field("speckle_range", speckle_range);
  y.Field("max_volume_cells", max_volume_cells);
  y.Field("sigma_d_px", sigma_d_px);
}

double SgmDisparityBytes(cv::Size size, const SgmOptions& o) {
  const double px = static_cast<double>(size.width) * size.height;
  const double dp = (o.max_disparity + 15) / 16 * 16;
  // cost (1 B) and forward sums (2 B) per pixel and disparity, plus the stripes' overlap (3
  // paths: one row of each per thread); census, results.
  const double volume = o.paths == 3 ? size.width * dp * 3 * 16 : px * dp * 3 * 1.3;
  return volume + px * (2 * 8 + 3 * 4 + 10);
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
  if (static_cast<double>(w) * h * dp > o.max_volume_cells && w >= 64 && h >= 48) {
    cv::Mat lh, rh;
    cv::resize(left, lh, cv::Size(w / 2, h / 2), 0, 0, cv::INTER_AREA);
    cv::resize(right, rh, lh.size(), 0, 0, cv::INTER_AREA);
    SgmOptions oh = o;
    oh.max_disparity = std::max(3, (nd + 1) / 2 + 1);
    oh.speckle_window = o.speckle_window / 4;
    oh.speckle_range = o.speckle_range / 2;
    const DisparityMap half = ComputeSgmDisparity(lh, rh, oh);
    // Pixel 2i and 2i + 1 take the half-resolution pixel i (exactly 2x; an odd last row or
    // column has none of its own and stays unmatched).
    DisparityMap out;
    out.disparity = cv::Mat(left.size(), CV_32F, cv::Scalar(kNaN));
    out.sigma = cv::Mat(left.size(), CV_32F, cv::Scalar(kNaN));
    out.confidence = cv::Mat::zeros(left.size(), CV_32F);
    const cv::Rect even(0, 0, lh.cols * 2, lh.rows * 2);
    cv::resize(half.disparity * 2.0, out.disparity(even), even.size(), 0, 0, cv::INTER_NEAREST);
    cv::resize(half.sigma * 2.0, out.sigma(even), even.size(), 0, 0, cv::INTER_NEAREST);
    cv::resize(half.confidence, out.confidence(even), even.size(), 0, 0, cv::INTER_NEAREST);
    out.limit_searched = half.limit_searched;
    out.limit_hits = half.limit_hits;
    return out;
  }
  auto T0 = std::chrono::steady_clock::now();
  auto lap = [&](const char* what) {
    static const bool on = std::getenv("SERDP_SGM_PROFILE") != nullptr;
    const auto t = std::chrono::steady_clock::now();
    if (on) std::fprintf(stderr, "%s %.2f ms\n", what, std::chrono::duration<double, std::milli>(t - T0).count());
    T0 = t;
  };
  const cv::Mat cl = detail::Census(left), cr = detail::Census(right);
  lap("census");
  const size_t n = static_cast<size_t>(w) * h;
  thread_local Workspace ws;
  // Horizontal stripes, one per thread, each scanned with o.stripe_overlap rows of run-up past
  // its ends so that the vertical and diagonal paths arrive settled (Hirschmueller 2008 tiles
  // large images the same way).
  const int threads = std::max(1, tbb::this_task_arena::max_concurrency());
  const int stripes = std::clamp(h / std::max(1, 4 * o.stripe_overlap), 1, threads);
  std::vector<sgm_detail::Stripe> parts(static_cast<size_t>(stripes));
  size_t scratch = 0;
  for (int i = 0; i < stripes; ++i) {
    sgm_detail::Stripe& s = parts[static_cast<size_t>(i)];
    s.census_left = cl.ptr<std::uint64_t>(0);
    s.census_right = cr.ptr<std::uint64_t>(0);
    s.guide = left.ptr<std::uint8_t>(0);
    s.w = w;
    s.h = h;
    s.d_count = nd;
    s.dp = dp;
    s.margin = kCensusRx;
    s.p1 = o.p1;
    s.p2 = o.p2;
    s.p2_grad = o.p2_grad;
    s.paths = o.paths;
    s.out_begin = h * i / stripes;
    s.out_end = h * (i + 1) / stripes;
    s.scan_begin = i == 0 ? 0 : std::max(0, s.out_begin - o.stripe_overlap);
    s.scan_end = i == stripes - 1 ? h : std::min(h, s.out_end + o.stripe_overlap);
    if (o.paths == 3) s.scan_end = s.out_end;  // one pass down: run-up above only
    scratch += static_cast<size_t>(o.paths == 3 ? 1 : s.scan_end - s.scan_begin) * w * dp;
  }
  std::uint8_t* cost = ws.cost.Get(scratch);
  std::int16_t* sum = ws.sum.Get(scratch);
  WtaPixel* const wta = ws.wta.Get(n);
  for (auto& s : parts) {
    s.cost = cost;
    s.sum = sum;
    const size_t len = static_cast<size_t>(o.paths == 3 ? 1 : s.scan_end - s.scan_begin) * w * dp;
    cost += len, sum += len;
  }
  // SERDP_SGM_NO_AVX2 forces the SSE2 kernels (tests compare the two).
  const bool avx2 = HaveAvx2() && std::getenv("SERDP_SGM_NO_AVX2") == nullptr;
  tbb::parallel_for(0, stripes, [&](int i) {
    (avx2 ? sgm_detail::avx2::MatchStripe : sgm_detail::sse2::MatchStripe)(parts[static_cast<size_t>(i)], wta);
  });
  lap("wta");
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
      const WtaPixel* r = wta + static_cast<size_t>(y) * w;
      // The right view's disparity: of the left pixels landing on a right pixel, the cheapest.
      std::fill(right_cost.begin(), right_cost.end(), kFar);
      std::fill(right_d.begin(), right_d.end(), std::int16_t{-1});
      for (int x = kCensusRx; x < w - kCensusRx; ++x) {
        if (r[x].d < 0) continue;
        const int xr = x - r[x].d;
        if (r[x].best < right_cost[static_cast<size_t>(xr)])
          right_cost[static_cast<size_t>(xr)] = r[x].best, right_d[static_cast<size_t>(xr)] = r[x].d;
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
        if (p.second < kFar && static_cast<float>(p.second) * (1 - o.uniqueness) < static_cast<float>(p.best)) continue;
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
        const float margin =
            p.second < kFar ? static_cast<float>(p.second - p.best) / std::max<float>(p.second, 1) : 1.0f;
        conf[x] = std::min(1.0f, margin / 0.4f);
        sig[x] = o.sigma_d_px / std::max(0.05f, conf[x]);
      }
    }
    limit_searched += searched;
    limit_hits += hits;
  });
  lap("check");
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
  lap("speckle+out");
  ws.Trim(static_cast<size_t>(512) << 20);
  out.limit_searched = limit_searched;
  out.limit_hits = limit_hits;
  return out;
}

}  // namespace serdp::lsdslam::stereo
