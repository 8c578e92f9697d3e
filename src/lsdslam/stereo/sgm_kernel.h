#pragma once
// SGM kernels (internal): path aggregation and winner-takes-all on one cost volume, compiled
// twice from sgm_kernel.inc, for SSE2 (the x86-64 baseline) and AVX2, chosen at run time.
#include <cstddef>
#include <cstdint>

namespace serdp::lsdslam::stereo::sgm_detail {

// Never wins a minimum; adding P1 or P2 to it cannot overflow int16 (the adds saturate anyway).
constexpr std::int16_t kFar = 0x3fff;

struct Volume {
  const std::uint8_t* cost = nullptr;  // h x w x dp matching costs, d fastest
  int w = 0, h = 0;
  int dp = 0;  // disparities stored per pixel, a multiple of 16
  int p1 = 0, p2 = 0;
  // P2 is divided by 1 + |I(p) - I(p - r)| / p2_grad along each path (larger jumps are allowed
  // across intensity edges, Hirschmueller 2008); 0 = constant P2. guide: the left image, w x h.
  int p2_grad = 0;
  const std::uint8_t* guide = nullptr;
};

// Winner-takes-all over the summed paths of one pixel.
struct WtaPixel {
  std::int16_t d = -1;        // best disparity, -1 = none searched
  std::int16_t best = kFar;   // its aggregated cost
  std::int16_t second = kFar; // best cost with |d' - d| > 1
  std::int16_t left = kFar;   // cost at d - 1
  std::int16_t right = kFar;  // cost at d + 1
};

namespace sse2 {
// Sums the four paths of one pass into out (h x w x dp): forward = paths arriving from the
// left, top-left, top and top-right (rows top-down); backward = the mirror image.
void AggregatePass(const Volume& v, bool forward, std::int16_t* out);
// One row of both passes: the pixel x searches d < min(d_count, x - margin + 1).
void WtaRow(const std::int16_t* forward, const std::int16_t* backward, int w, int dp, int d_count, int margin,
            WtaPixel* out);
}  // namespace sse2
namespace avx2 {
void AggregatePass(const Volume& v, bool forward, std::int16_t* out);
void WtaRow(const std::int16_t* forward, const std::int16_t* backward, int w, int dp, int d_count, int margin,
            WtaPixel* out);
}  // namespace avx2

}  // namespace serdp::lsdslam::stereo::sgm_detail
