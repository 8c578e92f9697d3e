#pragma once
// serdp's dense matcher: semi-global matching (Hirschmueller 2008) on a census cost.
//  1. Census 9x7 of both images; cost C(x, y, d) = Hamming distance, d in [0, max_disparity).
//  2. Paths r (horizontal stripes in parallel): Lr(p, d) = C(p, d) + min(Lr(p - r, d),
//     Lr(p - r, d +- 1) + P1, min_k Lr(p - r, k) + P2) - min_k Lr(p - r, k), P2 lowered across
//     intensity edges; int16 lanes along d, SSE2 or AVX2 chosen at run time. Default: three
//     paths (left, right, top) in one pass down the image, one row of costs in memory; 4 or 8
//     paths scan forward and backward over a stored cost volume.
//  3. Winner-takes-all on the sum, uniqueness, left-right consistency (the right view's
//     disparity from the same sums), parabola sub-pixel, speckle filter.
//  4. A per-pixel disparity sigma from the cost curve (DisparityMap::sigma), see docs/stereo.md.
#include <opencv2/core.hpp>

#include "lsdslam/stereo/disparity.h"

namespace serdp {
class YamlWriter;
}

namespace serdp::lsdslam::stereo {

struct SgmOptions {
  int max_disparity = 128;  // search d in [0, max_disparity)
  // Smoothness penalties in census bits (a 9x7 census costs 0..62). Chosen on the Middlebury
  // pairs (docs/stereo.md): a weak P2 lowered further across intensity edges did best.
  int p1 = 16, p2 = 96;
  int p2_grad = 8;  // P2 / (1 + |dI| / p2_grad) along each path; 0 = constant P2
  // The best sum must beat every sum with |d - d_best| > 1 by this fraction: second * (1 - u) >= best.
  float uniqueness = 0.15f;
  int max_lr_diff = 1;  // left-right check tolerance (px); < 0 = off
  // 3 (left, right, top: one pass), 4 (and bottom) or 8 (and the diagonals). On Middlebury three
  // were the most accurate (bad-2 cone 0.0242, Cloth3 0.0080; four 0.0290 / 0.0091, eight
  // 0.0293 / 0.0087) and the fastest: no cost volume (docs/stereo.md).
  int paths = 3;
  // Rows of run-up where the image is split into one stripe per thread (the vertical paths
  // enter a stripe settled; 0 changed bad-2 on Middlebury by < 0.0001).
  int stripe_overlap = 16;
  int speckle_window = 100;  // regions of up to this many pixels ...
  float speckle_range = 2;   // ... differing from their surround by more than this (px) are removed
  // A pair whose cost volume (width x height x disparities) exceeds this is matched at half
  // resolution (INTER_AREA) and the disparity, its sigma and the range doubled back: wide
  // ranges on large images (the tank at 640x480, 0.25 m: 329 px) stay fast and small.
  double max_volume_cells = 6e7;
  // sigma of a fully confident match (px); DisparityMap::sigma = sigma_d_px / max(confidence,
  // 0.05), checked against the simulator's ground truth (tests/stereo/sgm_sim_test.cpp).
  float sigma_d_px = 0.5f;
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};

// Grey or BGR 8-bit input of equal size, already rectified. Throws InvalidArgument for bad
// input or a pair narrower than max_disparity + 10. disparity: NaN where rejected; confidence
// in [0, 1] from the uniqueness margin; sigma: CV_32F disparity standard deviation (px).
// limit_searched / limit_hits as for ComputeSerdpDisparity.
DisparityMap ComputeSgmDisparity(const cv::Mat& left, const cv::Mat& right, const SgmOptions& options = {});

// Peak bytes ComputeSgmDisparity allocates for a pair of `size` (cost volume and the two pass sums).
double SgmDisparityBytes(cv::Size size, const SgmOptions& options);

// Whether the AVX2 kernels are used on this CPU (else SSE2).
bool SgmUsesAvx2();

}  // namespace serdp::lsdslam::stereo
