#pragma once
// Direct image alignment. SE(3): photometric residuals of a keyframe's semi-dense points
// against a new frame (LSD-SLAM's odometry). Sim(3): photometric + inverse-depth residuals
// between two keyframes (constraint search). Residuals are normalised by their propagated
// variance, Huber-weighted, and minimised by Levenberg-Marquardt coarse to fine.
#include <memory>
#include <vector>

#include "lsdslam/frame.h"
#include "lsdslam/lie.h"
#include "lsdslam/options.h"

namespace serdp::lsdslam {

// A keyframe's points with valid inverse depth, per level, in keyframe coordinates.
struct TrackingReference {
  struct Point {
    Eigen::Vector3f p;  // ray / idepth
    float idepth, var, intensity;
    int pixel;  // index into the level's image
    // The keyframe's own right image agrees with this point's depth (MakeTrackingReference's
    // `right`): only such points enter the right-view residuals of TrackSE3.
    uint8_t right_ok = 1;
  };
  std::array<std::vector<Point>, kPyramidLevels> points;
  int frame_id = -1;
  float mean_idepth = 1.f;
};
// occluded_margin > 0: skip points next to a clearly nearer one (Options::tracking_occluded_margin),
// and with occluded_both_sides next to a clearly farther one too.
// right (the keyframe's rectified right view at x = +baseline): Point::right_ok = the right image
// at the point's disparity matches within 3 sigma (pixel noise + depth variance); points on
// occluding contours and half-occluded background fail it. Without it every point is right_ok.
// The points' intensities are the keyframe's tracking image (Frame::tracking_image): the frames
// it is aligned with are compared on theirs.
std::shared_ptr<const TrackingReference> MakeTrackingReference(const Frame& keyframe, const DepthLevels& depth,
                                                               float occluded_margin = 0.f,
                                                               const Frame* right = nullptr, float baseline = 0.f,
                                                               float pixel_noise2 = 16.f,
                                                               bool occluded_both_sides = false);

struct TrackingResult {
  Sim3 target_from_ref;  // scale 1 for SE(3) tracking
  bool diverged = false;
  bool good = false;
  float good_per_all = 0, good_per_good_bad = 0;  // at the finest level
  float point_usage = 0;                          // visible fraction of reference points
  float mean_residual = 0;                        // mean normalised |r| at the finest level
  float affine_a = 1, affine_b = 0;
  Matrix7d hessian = Matrix7d::Zero();  // J^T W J at the finest level ([v w sigma])
  int iterations = 0;
  // Level-1 reference pixels that tracked badly (1 = bad); empty unless level 1 was tracked.
  std::vector<uint8_t> bad_level1;
};

struct AlignmentLevels {
  int coarsest = 3, finest = 1;
};

// SE(3) odometry: target = new frame, ref = keyframe points. Float residuals and Jacobians,
// normal equations accumulated 4 points at a time (float within blocks of 64 points, double
// across blocks); the residual pass and the normal equations are separate, so a rejected LM
// step costs one warp + weight pass only. Deterministic; no allocation after the first call on
// a thread (per-thread workspace).
TrackingResult TrackSE3(const TrackingReference& ref, const Frame& target, const SE3& target_from_ref_init,
                        const Options& opt, AlignmentLevels levels);
// The straightforward double-precision implementation of the same alignment (normal equations
// rebuilt for every trial step, one extra evaluation per level). Kept as the oracle for tests
// and the peer in lsdslam_bench; TrackSE3 must agree with it.
TrackingResult TrackSE3Reference(const TrackingReference& ref, const Frame& target, const SE3& target_from_ref_init,
                                 const Options& opt, AlignmentLevels levels);

// Sim(3) keyframe-to-keyframe alignment with depth residuals against `target_depth`.
TrackingResult TrackSim3(const TrackingReference& ref, const Frame& target, const DepthLevels& target_depth,
                         const Sim3& target_from_ref_init, const Options& opt, AlignmentLevels levels);

// Reciprocal consistency of a keyframe pair: ab = b_from_a, ba = a_from_b (both TrackSim3);
// the Mahalanobis norm of Log(b_from_a * a_from_b) under both alignments' covariances (the
// inverse Hessians, the second mapped through the adjoint of the first).
double ReciprocalMahalanobis(const TrackingResult& ab, const TrackingResult& ba);

}  // namespace serdp::lsdslam
