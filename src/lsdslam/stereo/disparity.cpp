#include "lsdslam/stereo/disparity.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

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

namespace serdp::lsdslam::stereo {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
using detail::Census;
using detail::kCensusRx;
using detail::kCensusRy;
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
  SERDP_CHECK_ARG(coarse_to_fine_above >= 0, "matcher coarse_to_fine_above must be >= 0 (0 = never)");
  SERDP_CHECK_ARG(coarse_to_fine_check_px >= 0, "matcher coarse_to_fine_check_px must be >= 0");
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
  y.Field("coarse_to_fine_above", coarse_to_fine_above);
  y.Field("coarse_to_fine_check_px", coarse_to_fine_check_px);
}

int MaxDisparityForDepth(double f_px, double baseline_m, double min_depth_m, int width, bool* clamped) {
  SERDP_CHECK_ARG(std::isfinite(f_px) && f_px > 0 && std::isfinite(baseline_m) && baseline_m > 0,
                  "disparity range needs f > 0 and baseline > 0");
  SERDP_CHECK_ARG(std::isfinite(min_depth_m) && min_depth_m > 0, "min_depth must be > 0, got ", min_depth_m);
  // Census margins each side plus 3 disparities: beyond width - 12 nothing is left to match.
  const int widest = std::clamp(width - 2 * kCensusRx - 4, 3, 1024);
  const double want = std::ceil(f_px * baseline_m / min_depth_m) + 2;
  if (clamped) *clamped = want > widest;
  return want > widest ? widest : std::max(3, static_cast<int>(want));
}

namespace {

// Per-pixel search window [lo, hi] (CV_16SC2) from a half-resolution disparity map: the
// coarse matches in the 3x3 coarse neighbourhood, doubled, +-2 px; (-1, -1) where no coarse
// neighbour matched (that pixel searches the whole range).
cv::Mat WindowsFromCoarse(const cv::Mat& coarse, cv::Size full, int d_lo, int d_hi) {
  cv::Mat win(full, CV_16SC2, cv::Scalar(-1, -1));
  tbb::parallel_for(tbb::blocked_range<int>(0, full.height), [&](const auto& range) {
    for (int y = range.begin(); y != range.end(); ++y) {
      auto* out = win.ptr<cv::Vec2s>(y);
      const int cy = y / 2;
      for (int x = 0; x < full.width; ++x) {
        const int cx = x / 2;
        float mn = 1e9f, mx = -1e9f;
        for (int yy = std::max(0, cy - 1); yy <= std::min(coarse.rows - 1, cy + 1); ++yy) {
          const float* c = coarse.ptr<float>(yy);
          for (int xx = std::max(0, cx - 1); xx <= std::min(coarse.cols - 1, cx + 1); ++xx)
            if (std::isfinite(c[xx])) mn = std::min(mn, c[xx]), mx = std::max(mx, c[xx]);
        }
        if (mx < mn) continue;
        const int lo = std::max(d_lo, static_cast<int>(std::floor(2 * mn)) - 2);
        const int hi = std::min(d_hi, static_cast<int>(std::ceil(2 * mx)) + 2);
        if (hi - lo >= 2) out[x] = cv::Vec2s(static_cast<short>(lo), static_cast<short>(hi));
      }
    }
  });
  return win;
}

// The census matcher on one level. windows: empty = every pixel searches
// [min_disparity, max_disparity); else per pixel as WindowsFromCoarse.
DisparityMap MatchLevel(const cv::Mat& left, const cv::Mat& right, const MatcherOptions& o, const cv::Mat& windows) {
  const int w = left.cols, h = left.rows;
  DisparityMap out;
  out.disparity.create(left.size(), CV_32F);
  out.disparity.setTo(kNaN);
  out.confidence = cv::Mat::zeros(left.size(), CV_32F);
  if (w < 2 * kCensusRx + 3 || h < 2 * kCensusRy + 2 * kRowStep + 1) return out;
  const cv::Mat cl = Census(left), cr = Census(right);
  const float min_grad2 = 4.0f * o.min_gradient * o.min_gradient;  // compare (2 g)^2, central differences

  const int y_begin = kCensusRy + kRowStep, y_end = h - kCensusRy - kRowStep;
  if (y_end <= y_begin) return out;
  std::atomic<size_t> limit_searched{0}, limit_hits{0};
  tbb::parallel_for(tbb::blocked_range<int>(y_begin, y_end), [&](const auto& range) {
    size_t searched = 0, hits = 0;
    std::vector<int> cost(static_cast<size_t>(o.max_disparity));
    std::vector<int> right_best(static_cast<size_t>(w));  // per row: right pixel -> its best d (full search)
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
      auto cost_lr = [&](int x, int d) {
        return 2 * Hamming(L[x], R[x - d]) + Hamming(Lu[x], Ru[x - d]) + Hamming(Ld[x], Rd[x - d]);
      };
      auto cost_rl = [&](int xr, int d) {
        return 2 * Hamming(R[xr], L[xr + d]) + Hamming(Ru[xr], Lu[xr + d]) + Hamming(Rd[xr], Ld[xr + d]);
      };
      const std::uint8_t* im = left.ptr<std::uint8_t>(y);
      const std::uint8_t* up = left.ptr<std::uint8_t>(y - 1);
      const std::uint8_t* dn = left.ptr<std::uint8_t>(y + 1);
      const cv::Vec2s* wrow = windows.empty() ? nullptr : windows.ptr<cv::Vec2s>(y);
      float* dout = out.disparity.ptr<float>(y);
      float* cout = out.confidence.ptr<float>(y);
      for (int x = kCensusRx + o.min_disparity; x < w - kCensusRx; ++x) {
        const float gx = static_cast<float>(im[x + 1]) - static_cast<float>(im[x - 1]);
        const float gy = static_cast<float>(dn[x]) - static_cast<float>(up[x]);
        if (gx * gx + gy * gy < min_grad2) continue;
        const bool windowed = wrow && wrow[x][0] >= 0;
        const int lo = windowed ? wrow[x][0] : o.min_disparity;
        const int dmax = std::min(windowed ? static_cast<int>(wrow[x][1]) : o.max_disparity - 1, x - kCensusRx);
        if (dmax < lo + 2) continue;
        // Left -> right search along the scanline.
        int c1 = 1 << 30, d1 = -1;
        for (int d = lo; d <= dmax; ++d) {
          const int c = cost_lr(x, d);
          cost[static_cast<size_t>(d)] = c;
          if (c < c1) c1 = c, d1 = d;
        }
        // Windowed: uniqueness and the left-right check also look coarse_to_fine_check_px beyond
        // the window, or a narrow window would accept what a full search rejects (measured on
        // Middlebury cone: bad-2 0.072 without, 0.046 with 16 px, 0.048 for the full search).
        int ulo = lo, uhi = dmax;
        if (windowed) {
          ulo = std::max(o.min_disparity, lo - o.coarse_to_fine_check_px);
          uhi = std::min(std::min(o.max_disparity - 1, x - kCensusRx), dmax + o.coarse_to_fine_check_px);
          for (int d = ulo; d < lo; ++d) cost[static_cast<size_t>(d)] = cost_lr(x, d);
          for (int d = dmax + 1; d <= uhi; ++d) cost[static_cast<size_t>(d)] = cost_lr(x, d);
        }
        if (dmax == o.max_disparity - 1) {
          ++searched;
          hits += d1 >= dmax - 1 ? 1 : 0;
        }
        int c2 = 1 << 30;
        for (int d = ulo; d <= uhi; ++d)
          if (std::abs(d - d1) > 1) c2 = std::min(c2, cost[static_cast<size_t>(d)]);
        if (c2 == (1 << 30)) continue;
        const float uniq = static_cast<float>(c2 - c1) / static_cast<float>(std::max(c2, 1));
        if (uniq < o.min_uniqueness) continue;
        // Right -> left check from the matched right pixel, over the same window (memoised on
        // full searches: neighbouring left pixels often land on the same right pixel).
        const int xr = x - d1;
        int dr = -1;
        if (!windowed) {
          int& memo = right_best[static_cast<size_t>(xr)];
          if (memo < 0) {
            const int dmax_r = std::min(o.max_disparity - 1, w - kCensusRx - 1 - xr);
            int cr1 = 1 << 30;
            for (int d = o.min_disparity; d <= dmax_r; ++d) {
              const int c = cost_rl(xr, d);
              if (c < cr1) cr1 = c, memo = d;
            }
          }
          dr = memo;
        } else {
          const int dmax_r = std::min(uhi, w - kCensusRx - 1 - xr);
          int cr1 = 1 << 30;
          for (int d = ulo; d <= dmax_r; ++d) {
            const int c = cost_rl(xr, d);
            if (c < cr1) cr1 = c, dr = d;
          }
        }
        const int lr = std::abs(dr - d1);
        if (lr > o.max_lr_diff) continue;
        // Sub-pixel: vertex of the SAD of a 7x3 intensity window at d-1, d, d+1; the
        // census cost is too coarse (integer, flat) for a good vertex.
        float sub = 0;
        if (d1 > lo && d1 < dmax) {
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
    limit_searched += searched;
    limit_hits += hits;
  });
  out.limit_searched = limit_searched;
  out.limit_hits = limit_hits;
  return out;
}

}  // namespace

DisparityMap ComputeSerdpDisparity(const cv::Mat& left_in, const cv::Mat& right_in, const MatcherOptions& o) {
  o.Validate();
  const cv::Mat left = ToGrey(left_in, "left"), right = ToGrey(right_in, "right");
  SERDP_CHECK_ARG(left.size() == right.size(), "left and right sizes differ: ", left.cols, "x", left.rows, " vs ",
                  right.cols, "x", right.rows);
  const int range = o.max_disparity - o.min_disparity;
  if (o.coarse_to_fine_above <= 0 || range <= o.coarse_to_fine_above || left.cols < 64 || left.rows < 48)
    return MatchLevel(left, right, o, cv::Mat());
  // Wide range: a half-resolution pass over the whole range finds where to look, then full
  // resolution searches only there (cost ~ 1/8 of the range at full resolution plus a few
  // disparities per pixel). The search-limit counts come from the coarse pass.
  cv::Mat lh, rh;
  cv::resize(left, lh, cv::Size(left.cols / 2, left.rows / 2), 0, 0, cv::INTER_AREA);
  cv::resize(right, rh, lh.size(), 0, 0, cv::INTER_AREA);
  MatcherOptions oc = o;
  oc.min_disparity = o.min_disparity / 2;
  oc.max_disparity = std::max(oc.min_disparity + 3, (o.max_disparity + 1) / 2 + 1);
  oc.coarse_to_fine_above = 0;
  const DisparityMap coarse = MatchLevel(lh, rh, oc, cv::Mat());
  const cv::Mat windows = WindowsFromCoarse(coarse.disparity, left.size(), o.min_disparity, o.max_disparity - 1);
  DisparityMap fine = MatchLevel(left, right, o, windows);
  fine.limit_searched += coarse.limit_searched;
  fine.limit_hits += coarse.limit_hits;
  return fine;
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
