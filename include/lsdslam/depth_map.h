#pragma once
// The keyframe's semi-dense inverse-depth map: one EKF hypothesis per pixel, refined by
// small-baseline epipolar stereo against tracked frames, propagated to the next keyframe,
// regularised and hole-filled. Owned by one thread (the mapping); results are published to
// the keyframe Frame through WriteToKeyframe().
//
// Extension hooks (used by lsdslam/stereo): FuseMeasurement() / FuseMeasurementImage() feed
// external inverse-depth measurements with their own variance through the same EKF as the
// temporal stereo; InitializeFromDepth() seeds a keyframe from a given depth map.
#include <cstdint>
#include <random>
#include <vector>

#include "lsdslam/frame.h"
#include "lsdslam/lie.h"
#include "lsdslam/options.h"

namespace serdp::lsdslam {

struct DepthHypothesis {
  bool valid = false;
  bool measured = false;                        // fused a static-stereo measurement
  float idepth = 0, var = 0;                    // EKF state
  float idepth_smoothed = 0, var_smoothed = 0;  // regularised (used by tracking and output)
  int validity = 0;
  int blacklist = 0;
  int next_stereo_frame_min_id = 0;
};

// A tracked frame handed to the mapping, with its pose relative to the keyframe.
struct MappingFrame {
  FramePtr frame;
  SE3 frame_from_kf;
  std::vector<uint8_t> bad_level1;               // keyframe level-1 pixels that tracked badly (may be empty)
  float tracking_residual = 0;                   // mean normalised residual of the tracking
  Matrix7d tracking_hessian = Matrix7d::Zero();  // of frame_from_kf (left perturbation, [v w sigma])
};

struct DepthMapStats {
  int created = 0, updated = 0, inconsistent = 0, failed = 0, out_of_bounds = 0, skipped = 0;
};

class DepthMap {
 public:
  DepthMap(const PinholeCamera& camera, const Options& options);

  // Random inverse depth in [0.5, 1.5] (variance var_random_init_initial) on textured pixels.
  void InitializeRandom(FramePtr keyframe);
  // Seeds every pixel with var > 0 (e.g. ground truth, or a stereo depth map).
  void InitializeFromDepth(FramePtr keyframe, const ImageF& idepth, const ImageF& var, int validity = 20);
  // Re-activation: restores a finalised keyframe's hypotheses.
  void Restore(FramePtr keyframe, std::vector<DepthHypothesis> hypotheses);

  // observeDepth -> fillHoles -> regularize -> write into the keyframe.
  DepthMapStats Update(const std::vector<MappingFrame>& frames);
  // Builds this map for `new_keyframe` from `old` (forward warp, collision merge), then
  // regularises, fills holes and (if enabled) rescales to mean idepth 1. Returns the factor
  // applied to inverse depths (1 when rescaling is off).
  float PropagateFrom(const DepthMap& old, FramePtr new_keyframe, const SE3& new_from_old,
                      const std::vector<uint8_t>& bad_level1);
  // fillHoles -> regularize -> write (when the keyframe is left).
  void Finalize();

  // One external inverse-depth measurement at keyframe pixel (x, y), fused by the EKF
  // (creates a hypothesis where none exists).
  void FuseMeasurement(int x, int y, float idepth, float var);
  // Forward-warps a frame's measurement image into the keyframe and fuses each pixel.
  void FuseMeasurementImage(const DepthMeasurementImage& m, const PinholeCamera& frame_camera,
                            const SE3& kf_from_frame);

  void Regularize(bool remove_occlusions);
  void FillHoles();
  // Publishes the smoothed hypotheses as the keyframe's DepthLevels.
  void WriteToKeyframe();
  float MeanIdepth() const;
  int NumValid() const;

  const FramePtr& keyframe() const { return keyframe_; }
  const std::vector<DepthHypothesis>& hypotheses() const { return hyp_; }
  const DepthHypothesis& at(int x, int y) const { return hyp_[static_cast<size_t>(y) * width_ + x]; }
  int num_updates() const { return num_updates_; }
  bool reactivated() const { return reactivated_; }

 private:
  // Epipolar line search for keyframe pixel (x, y) in `mf`; 0 on success, -1 out of bounds /
  // line too short, -2 ambiguous, -3 no good match, -4 bad epipolar geometry.
  // Per-frame epipolar geometry, computed once per update (not per pixel).
  struct EplGeometry {
    Eigen::Matrix3f R;  // frame_from_kf rotation
    Eigen::Vector3f t;  // frame_from_kf translation
    Eigen::Vector3f c;  // frame centre in keyframe coordinates
  };
  static EplGeometry Geometry(const MappingFrame& mf);
  int LineStereo(int x, int y, float prior, float min_idepth, float max_idepth, const MappingFrame& mf,
                 const EplGeometry& g, float* idepth, float* var, float* epl_length) const;
  void ObservePixel(int x, int y, const std::vector<MappingFrame>& frames, const std::vector<EplGeometry>& geo,
                    DepthMapStats* stats);
  DepthHypothesis& H(int x, int y) { return hyp_[static_cast<size_t>(y) * width_ + x]; }

  PinholeCamera camera_;
  Options opt_;
  int width_, height_;
  FramePtr keyframe_;
  std::vector<DepthHypothesis> hyp_;
  // Regularize / FillHoles read a snapshot of the EKF state as planes (4 B per pixel each,
  // not the 32 B hypothesis) so the 5x5 windows vectorise across x and write in place.
  void SnapshotPlanes();
  std::vector<float> plane_idepth_, plane_var_;
  std::vector<int> plane_validity_, plane_valid_;
  int num_updates_ = 0;
  bool reactivated_ = false;
  std::mt19937 rng_;
};

}  // namespace serdp::lsdslam
