#pragma once
// Disparity on a rectified pair: OpenCV SGBM as the dense baseline, and serdp's semi-dense
// matcher for SLAM (only pixels with enough image gradient, census cost along the scanline,
// sub-pixel, left-right checked, with a per-pixel confidence).
//
// Convention (Middlebury): a left pixel x matches right pixel x - d, d > 0. Pixels with no
// match hold NaN.
#include <opencv2/core.hpp>

namespace serdp {
class YamlWriter;
}

namespace serdp::lsdslam::stereo {

struct DisparityMap {
  cv::Mat disparity;       // CV_32F, pixels, NaN = no match
  cv::Mat confidence;      // CV_32F in [0, 1], 0 where no match
  cv::Mat sigma;           // CV_32F disparity standard deviation (px), NaN where no match; dense matcher only
  double Density() const;  // fraction of pixels with a disparity
  // serdp matcher only: pixels whose search ran to max_disparity (not cut short by the image
  // border), and how many of them had their best cost on the last two disparities searched --
  // a sign that the true disparity lies beyond the range (objects closer than it allows).
  size_t limit_searched = 0, limit_hits = 0;
};

struct SgbmOptions {
  int max_disparity = 128;  // rounded up to a multiple of 16
  int block_size = 5;
  int uniqueness = 10;  // percent
  int speckle_window = 100;
  int speckle_range = 2;
  int disp12_max_diff = 1;
  bool three_way = true;  // MODE_SGBM_3WAY (fast) instead of MODE_SGBM
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};

// Grey or BGR 8-bit input; confidence is 1 wherever SGBM returned a disparity. Throws
// InvalidArgument when the pair is not wider than max_disparity + block_size (OpenCV's limit).
DisparityMap ComputeSgbmDisparity(const cv::Mat& left, const cv::Mat& right, const SgbmOptions& options = {});

struct MatcherOptions {
  int max_disparity = 128;  // search d in [min_disparity, max_disparity)
  int min_disparity = 0;
  // Pixels whose gradient magnitude (central differences, grey levels per pixel) is below
  // this are not matched: along the scanline they carry no information.
  float min_gradient = 6.0f;
  // The best census cost must beat the best cost away from it (|d - d_best| > 1) by this
  // fraction: (c2 - c1) / c2 >= min_uniqueness.
  float min_uniqueness = 0.12f;
  // Accept when the right-to-left search lands within this many pixels.
  int max_lr_diff = 1;
  // Uniqueness at which the confidence saturates at 1.
  float full_confidence_uniqueness = 0.4f;
  // Ranges wider than this many disparities are searched coarse-to-fine: the whole range at
  // half resolution, then at full resolution only around what the 3x3 coarse neighbourhood
  // found (+-2 px); pixels without a coarse neighbour search the whole range. 0 = never.
  int coarse_to_fine_above = 128;
  int coarse_to_fine_check_px = 16;  // uniqueness and left-right check reach this far past the window
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};

// The search range that finds every depth from min_depth_m to infinity on a rectified pair
// of focal f_px and baseline_m: ceil(f B / min_depth) + 2 (sub-pixel margin), capped at what an
// image width-px wide can match (*clamped set when capped).
int MaxDisparityForDepth(double f_px, double baseline_m, double min_depth_m, int width, bool* clamped = nullptr);

// Grey or BGR 8-bit input of equal size. Runs rows in parallel (TBB).
DisparityMap ComputeSerdpDisparity(const cv::Mat& left, const cv::Mat& right, const MatcherOptions& options = {});

// Accuracy against ground truth (Middlebury style). gt: CV_32F disparity, <= 0 or non-finite
// = unknown. bad-N counts pixels with both a ground truth and an estimate whose error > N px.
struct DisparityScore {
  double density = 0;         // pixels with an estimate / all pixels
  double gt_coverage = 0;     // pixels with GT that got an estimate / pixels with GT
  double bad1 = 0, bad2 = 0;  // fractions (0..1) of the evaluated pixels
  double mean_abs_error = 0;
  size_t evaluated = 0;
};
DisparityScore ScoreDisparity(const cv::Mat& disparity, const cv::Mat& gt);

// Peak bytes one ComputeSerdpDisparity / ComputeSgbmDisparity of a pair of `size` allocates
// (grey copies, census, cost buffers, results; not the caller's inputs): an estimate to refuse
// an input against a memory limit before allocating.
double SerdpDisparityBytes(cv::Size size, const MatcherOptions& options);
double SgbmDisparityBytes(cv::Size size, const SgbmOptions& options);

}  // namespace serdp::lsdslam::stereo
