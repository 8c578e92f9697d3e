#include "lsdslam/stereo/disparity.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/yaml.h"

namespace serdp::lsdslam::stereo {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
// Census window 9x7: 62 comparison bits fit one uint64; wide along the scanline where the
// disparity search runs.
constexpr int kCensusRx = 4, kCensusRy = 3;
constexpr int kRowStep = 2;  // rows aggregated above and below

cv::Mat ToGrey(const cv::Mat& img, const char* which) {
  SERDP_CHECK_ARG(!img.empty(), which, " image is empty");
  SERDP_CHECK_ARG(img.depth() == CV_8U && (img.channels() == 1 || img.channels() == 3), which,
                  " image must be 8-bit grey or BGR, got type ", img.type());
  if (img.channels() == 1) return img;
  cv::Mat g;
  cv::cvtColor(img, g, cv::COLOR_BGR2GRAY);
  return g;
}

cv::Mat Census(const cv::Mat& grey) {
  cv::Mat out(grey.size(), CV_64FC1, cv::Scalar(0));  // 64-bit storage for the bit strings
  const int w = grey.cols, h = grey.rows;
  const int n = w - 2 * kCensusRx;
  if (n <= 0) return out;
  tbb::parallel_for(tbb::blocked_range<int>(kCensusRy, std::max(kCensusRy, h - kCensusRy)), [&](const auto& r) {
    // Eight bits per byte plane: the compare-and-shift loop then runs 16 pixels per SSE op.
    const int len = n;  // a local: stores through uint8_t* may alias captured variables
    std::vector<std::uint8_t> planes(static_cast<size_t>(len) * 8);
    for (int y = r.begin(); y != r.end(); ++y) {
      std::fill(planes.begin(), planes.end(), 0);
      const std::uint8_t* __restrict c = grey.ptr<std::uint8_t>(y) + kCensusRx;
      int bit = 0;
      for (int dy = -kCensusRy; dy <= kCensusRy; ++dy) {
        for (int dx = -kCensusRx; dx <= kCensusRx; ++dx) {
          if (dx == 0 && dy == 0) continue;
          const std::uint8_t* __restrict nb = grey.ptr<std::uint8_t>(y + dy) + kCensusRx + dx;
          std::uint8_t* __restrict b = planes.data() + static_cast<size_t>(bit / 8) * static_cast<size_t>(len);
          for (int x = 0; x < len; ++x) b[x] = static_cast<std::uint8_t>((b[x] << 1) | (nb[x] > c[x] ? 1 : 0));
          ++bit;
        }
      }
      std::uint64_t* __restrict o = out.ptr<std::uint64_t>(y) + kCensusRx;
      const std::uint8_t* __restrict pl = planes.data();
      for (int x = 0; x < len; ++x) {
        std::uint64_t v = 0;
        for (int k = 0; k < 8; ++k) v |= static_cast<std::uint64_t>(pl[k * len + x]) << (8 * k);
        o[x] = v;
      }
    }
  });
  return out;
}

inline int Hamming(std::uint64_t a, std::uint64_t b) { return __builtin_popcountll(a ^ b); }

}  // namespace

double DisparityMap::Density() const {
  if (disparity.empty()) return 0;
  size_t n = 0;
  for (int y = 0; y < disparity.rows; ++y) {
    const float* d = disparity.ptr<float>(y);
    for (int x = 0; x < disparity.cols; ++x) n += std::isfinite(d[x]) ? 1 : 0;
  }
  return static_cast<double>(n) / static_cast<double>(disparity.total());
}

void SgbmOptions::Validate() const {
  SERDP_CHECK_ARG(max_disparity > 0 && max_disparity <= 1024, "SGBM max_disparity must be in 1..1024, got ",
                  max_disparity);
  SERDP_CHECK_ARG(block_size >= 1 && block_size % 2 == 1 && block_size <= 21, "SGBM block_size must be odd 1..21");
  SERDP_CHECK_ARG(uniqueness >= 0 && uniqueness <= 100, "SGBM uniqueness must be 0..100 percent");
  SERDP_CHECK_ARG(speckle_window >= 0 && speckle_range >= 0, "SGBM speckle settings must be >= 0");
}

void SgbmOptions::Describe(YamlWriter& y) const {
  y.Field("max_disparity", max_disparity);
  y.Field("block_size", block_size);
  y.Field("uniqueness", uniqueness);
  y.Field("speckle_window", speckle_window);
  y.Field("speckle_range", speckle_range);
  y.Field("disp12_max_diff", disp12_max_diff);
  y.Field("three_way", three_way);
}

DisparityMap ComputeSgbmDisparity(const cv::Mat& left_in, const cv::Mat& right_in, const SgbmOptions& o) {
  o.Validate();
  const cv::Mat left = ToGrey(left_in, "left"), right = ToGrey(right_in, "right");
  SERDP_CHECK_ARG(left.size() == right.size(), "left and right sizes differ");
  const int nd = (o.max_disparity + 15) / 16 * 16;
  // OpenCV asserts (or, in its worker threads, aborts) when the search range does not fit the
  // image: say so in our words, with the largest range that fits.
  if (left.cols <= nd + o.block_size) {
    const int fit = (left.cols - o.block_size - 1) / 16 * 16;
    throw InvalidArgument("the pair is " + std::to_string(left.cols) + " px wide: SGBM needs more than max_disparity " +
                          std::to_string(nd) + " (rounded up to 16) + block_size " + std::to_string(o.block_size) +
                          (fit >= 16 ? "; use a max_disparity <= " + std::to_string(fit) : "; the pair is too narrow"));
  }
  const int bs2 = o.block_size * o.block_size;
  auto sgbm = cv::StereoSGBM::create(0, nd, o.block_size, 8 * bs2, 32 * bs2, o.disp12_max_diff, 63, o.uniqueness,
                                     o.speckle_window, o.speckle_range,
                                     o.three_way ? cv::StereoSGBM::MODE_SGBM_3WAY : cv::StereoSGBM::MODE_SGBM);
  cv::Mat raw;
  try {
    sgbm->compute(left, right, raw);
  } catch (const cv::Exception& e) {
    throw Error("OpenCV SGBM failed on the " + std::to_string(left.cols) + "x" + std::to_string(left.rows) +
                " pair: " + e.err);
  }
  DisparityMap out;
  out.disparity.create(left.size(), CV_32F);
  out.confidence.create(left.size(), CV_32F);
  for (int y = 0; y < raw.rows; ++y) {
    const std::int16_t* r = raw.ptr<std::int16_t>(y);
    float* d = out.disparity.ptr<float>(y);
    float* c = out.confidence.ptr<float>(y);
    for (int x = 0; x < raw.cols; ++x) {
      const bool ok = r[x] > 0;  // fixed point, 16 per pixel; invalid = (minDisparity - 1) * 16
      d[x] = ok ? static_cast<float>(r[x]) / 16.0f : kNaN;
      c[x] = ok ? 1.0f : 0.0f;
    }
  }
  return out;
}

void MatcherOptions::Validate() const {
  SERDP_CHECK_ARG(min_disparity >= 0 && max_disparity >= min_disparity + 3,
                  "matcher needs 0 <= min_disparity and max_disparity >= min_disparity + 3, got ", min_disparity, "..",
                  max_disparity);
  SERDP_CHECK_ARG(max_disparity <= 1024, "matcher max_disparity must be <= 1024");
  SERDP_CHECK_ARG(min_gradient >= 0, "matcher min_gradient must be >= 0");
  SERDP_CHECK_ARG(min_uniqueness >= 0 && min_uniqueness < 1, "matcher min_uniqueness must be in [0, 1)");
  SERDP_CHECK_ARG(max_lr_diff >= 0, "matcher max_lr_diff must be >= 0");
  SERDP_CHECK_ARG(full_confidence_uniqueness > 0 && full_confidence_uniqueness <= 1,
                  "matcher full_confidence_uniqueness must be in (0, 1]");
}

void MatcherOptions::Describe(YamlWriter& y) const {
  y.Field("max_disparity", max_disparity);
  y.Field("min_disparity", min_disparity);
  y.Field("min_gradient", min_gradient);
  y.Field("min_uniqueness", min_uniqueness);
  y.Field("max_lr_diff", max_lr_diff);
  y.Field("full_confidence_uniqueness", full_confidence_uniqueness);
}

DisparityMap ComputeSerdpDisparity(const cv::Mat& left_in, const cv::Mat& right_in, const MatcherOptions& o) {
  o.Validate();
  const cv::Mat left = ToGrey(left_in, "left"), right = ToGrey(right_in, "right");
  SERDP_CHECK_ARG(left.size() == right.size(), "left and right sizes differ: ", left.cols, "x", left.rows, " vs ",
                  right.cols, "x", right.rows);
  const int w = left.cols, h = left.rows;
  DisparityMap out;
  out.disparity.create(left.size(), CV_32F);
  out.disparity.setTo(kNaN);
  out.confidence = cv::Mat::zeros(left.size(), CV_32F);
  if (w < 2 * kCensusRx + 3 || h < 2 * kCensusRy + 1) return out;
  const cv::Mat cl = Census(left), cr = Census(right);
  const float min_grad2 = 4.0f * o.min_gradient * o.min_gradient;  // compare (2 g)^2, central differences

  const int y_begin = kCensusRy + kRowStep, y_end = h - kCensusRy - kRowStep;
  if (y_end <= y_begin) return out;
  tbb::parallel_for(tbb::blocked_range<int>(y_begin, y_end), [&](const auto& range) {
    std::vector<int> cost(static_cast<size_t>(o.max_disparity));
    std::vector<int> right_best(static_cast<size_t>(w));  // per row: right pixel -> its best d
    for (int y = range.begin(); y != range.end(); ++y) {
      std::fill(right_best.begin(), right_best.end(), -1);
      const auto* L = cl.ptr<std::uint64_t>(y);
      const auto* R = cr.ptr<std::uint64_t>(y);
      // Cost = census of this row twice plus the rows kRowStep above and below: a 1-2-1
      // vertical aggregation (9x11 support) that halves the bad matches at 3 popcounts per d.
      const auto* Lu = cl.ptr<std::uint64_t>(y - kRowStep);
      const auto* Ru = cr.ptr<std::uint64_t>(y - kRowStep);
      const auto* Ld = cl.ptr<std::uint64_t>(y + kRowStep);
      const auto* Rd = cr.ptr<std::uint64_t>(y + kRowStep);
      const std::uint8_t* im = left.ptr<std::uint8_t>(y);
      const std::uint8_t* up = left.ptr<std::uint8_t>(y - 1);
      const std::uint8_t* dn = left.ptr<std::uint8_t>(y + 1);
      float* dout = out.disparity.ptr<float>(y);
      float* cout = out.confidence.ptr<float>(y);
      for (int x = kCensusRx + o.min_disparity; x < w - kCensusRx; ++x) {
        const float gx = static_cast<float>(im[x + 1]) - static_cast<float>(im[x - 1]);
        const float gy = static_cast<float>(dn[x]) - static_cast<float>(up[x]);
        if (gx * gx + gy * gy < min_grad2) continue;
        const int dmax = std::min(o.max_disparity - 1, x - kCensusRx);
        if (dmax < o.min_disparity + 2) continue;
        // Left -> right search along the scanline.
        int c1 = 1 << 30, d1 = -1;
        for (int d = o.min_disparity; d <= dmax; ++d) {
          const int c = 2 * Hamming(L[x], R[x - d]) + Hamming(Lu[x], Ru[x - d]) + Hamming(Ld[x], Rd[x - d]);
          cost[static_cast<size_t>(d)] = c;
          if (c < c1) c1 = c, d1 = d;
        }
        int c2 = 1 << 30;
        for (int d = o.min_disparity; d <= dmax; ++d)
          if (std::abs(d - d1) > 1) c2 = std::min(c2, cost[static_cast<size_t>(d)]);
        if (c2 == (1 << 30)) continue;
        const float uniq = static_cast<float>(c2 - c1) / static_cast<float>(std::max(c2, 1));
        if (uniq < o.min_uniqueness) continue;
        // Right -> left check from the matched right pixel (memoised: neighbouring left
        // pixels often land on the same right pixel).
        const int xr = x - d1;
        int& dr = right_best[static_cast<size_t>(xr)];
        if (dr < 0) {
          const int dmax_r = std::min(o.max_disparity - 1, w - kCensusRx - 1 - xr);
          int cr1 = 1 << 30;
          for (int d = o.min_disparity; d <= dmax_r; ++d) {
            const int c = 2 * Hamming(R[xr], L[xr + d]) + Hamming(Ru[xr], Lu[xr + d]) + Hamming(Rd[xr], Ld[xr + d]);
            if (c < cr1) cr1 = c, dr = d;
          }
        }
        const int lr = std::abs(dr - d1);
        if (lr > o.max_lr_diff) continue;
        // Sub-pixel: vertex of the SAD of a 7x3 intensity window at d-1, d, d+1; the
        // census cost is too coarse (integer, flat) for a good vertex.
        float sub = 0;
        if (d1 > o.min_disparity && d1 < dmax) {
          float sad[3] = {0, 0, 0};
          for (int dy = -1; dy <= 1; ++dy) {
            const std::uint8_t* lp = left.ptr<std::uint8_t>(y + dy);
            const std::uint8_t* rp = right.ptr<std::uint8_t>(y + dy);
            for (int dx = -3; dx <= 3; ++dx)
              for (int k = 0; k < 3; ++k)
                sad[k] += static_cast<float>(std::abs(static_cast<int>(lp[x + dx]) - rp[x + dx - (d1 + k - 1)]));
          }
          // Equiangular (V) fit: the right vertex model for an L1 cost.
          const float den = std::max(sad[0], sad[2]) - sad[1];
          if (den > 0) sub = std::clamp(0.5f * (sad[0] - sad[2]) / den, -0.5f, 0.5f);
        }
        dout[x] = static_cast<float>(d1) + sub;
        float conf = std::min(1.0f, uniq / o.full_confidence_uniqueness);
        if (lr > 0) conf *= 0.5f;
        cout[x] = conf;
      }
    }
  });
  return out;
}

DisparityScore ScoreDisparity(const cv::Mat& disparity, const cv::Mat& gt) {
  SERDP_CHECK_ARG(disparity.type() == CV_32F && gt.type() == CV_32F, "ScoreDisparity needs CV_32F maps");
  SERDP_CHECK_ARG(disparity.size() == gt.size(), "disparity ", disparity.cols, "x", disparity.rows,
                  " and ground truth ", gt.cols, "x", gt.rows, " sizes differ");
  DisparityScore s;
  size_t est = 0, with_gt = 0, b1 = 0, b2 = 0;
  double abs_sum = 0;
  for (int y = 0; y < gt.rows; ++y) {
    const float* d = disparity.ptr<float>(y);
    const float* g = gt.ptr<float>(y);
    for (int x = 0; x < gt.cols; ++x) {
      const bool has_est = std::isfinite(d[x]) && d[x] > 0;
      est += has_est;
      if (!(std::isfinite(g[x]) && g[x] > 0)) continue;
      ++with_gt;
      if (!has_est) continue;
      ++s.evaluated;
      const double e = std::abs(static_cast<double>(d[x]) - g[x]);
      abs_sum += e;
      b1 += e > 1.0;
      b2 += e > 2.0;
    }
  }
  s.density = static_cast<double>(est) / static_cast<double>(gt.total());
  s.gt_coverage = with_gt ? static_cast<double>(s.evaluated) / static_cast<double>(with_gt) : 0;
  if (s.evaluated) {
    const double n = static_cast<double>(s.evaluated);
    s.bad1 = static_cast<double>(b1) / n;
    s.bad2 = static_cast<double>(b2) / n;
    s.mean_abs_error = abs_sum / n;
  }
  return s;
}

double SerdpDisparityBytes(cv::Size size, const MatcherOptions& o) {
  const double px = static_cast<double>(size.width) * size.height;
  // 2 grey copies, 2 census images (8 B), disparity + confidence (4 B each); per-row cost
  // buffers of each worker thread are small.
  return px * (2 + 2 * 8 + 2 * 4) + 64.0 * size.width * (o.max_disparity + 8);
}

double SgbmDisparityBytes(cv::Size size, const SgbmOptions& o) {
  const double px = static_cast<double>(size.width) * size.height;
  const int nd = (o.max_disparity + 15) / 16 * 16;
  // 2 grey copies, OpenCV's 16-bit result and its internal disparity maps (~8 B), our float
  // disparity + confidence; the cost and aggregation buffers are per row (x threads, x 3 ways).
  return px * (2 + 2 + 8 + 8) + 3.0 * 16 * size.width * nd * 2 * 4;
}

}  // namespace serdp::lsdslam::stereo
