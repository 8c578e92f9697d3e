#pragma once
// SGM kernels (internal): path aggregation and winner-takes-all on one cost volume, compiled
// twice from sgm_kernel.inc, for SSE2 (the x86-64 baseline) and AVX2, chosen at run time.
#include <cstddef>
#include <cstdint>

namespace serdp::lsdslam::stereo::sgm_detail {

// Never wins a minimum; adding P1 or P2 to it cannot overflow int16 (the adds saturate anyway).
constexpr std::int16_t kFar = 0x3fff;

struct Stripe {
  // Census bit strings of both images and the left image, w x h each (row stride w).
  const std::uint64_t* census_left = nullptr;
  const std::uint64_t* census_right = nullptr;
  const std::uint8_t* guide = nullptr;
  int w = 0, h = 0;
  int d_count = 0;  // disparities searched, 0..d_count-1
  int dp = 0;       // stored per pixel, d_count rounded up to a multiple of 16
  int margin = 0;   // census margin: pixel x searches d < min(d_count, x - margin + 1)
  int p1 = 0, p2 = 0;
  // P2 is divided by 1 + |I(p) - I(p - r)| / p2_grad along each path (larger jumps are allowed
  // across intensity edges, Hirschmueller 2008); 0 = constant P2.
  int p2_grad = 0;
  // 8 (horizontal, vertical, diagonals), 4 (horizontal, vertical), both in a forward and a
  // backward scan over a stored cost volume; 3 (left, right, top) in one pass over the rows.
  int paths = 4;
  // Rows [scan_begin, scan_end) are aggregated; winners are written for [out_begin, out_end)
  // (inside it; the rest is run-up so paths enter the output rows already settled).
  int scan_begin = 0, scan_end = 0, out_begin = 0, out_end = 0;
  std::uint8_t* cost = nullptr;  // (scan_end - scan_begin) x w x dp scratch (3 paths: w x dp)
  std::int16_t* sum = nullptr;   // same size, scratch
};

// Winner-takes-all over the summed paths of one pixel.
struct WtaPixel {
  std::int16_t d = -1;         // best disparity, -1 = none searched
  std::int16_t best = kFar;    // its aggregated cost
  std::int16_t second = kFar;  // best cost with |d' - d| > 1
  std::int16_t left = kFar;    // cost at d - 1
  std::int16_t right = kFar;   // cost at d + 1
};

// Forward scan (paths from the left and the rows above) storing its sums, then the backward
// scan adding its own and taking the winner of each output pixel: wta is the whole image (w x h).
namespace sse2 {
void MatchStripe(const Stripe& s, WtaPixel* wta);
}  // namespace sse2
namespace avx2 {
void MatchStripe(const Stripe& s, WtaPixel* wta);
}  // namespace avx2

}  // namespace serdp::lsdslam::stereo::sgm_detail
