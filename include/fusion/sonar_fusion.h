#pragma once
// Acoustic update of the occupancy grid from one imaging-sonar ping (seed report 5.3,
// reference lsd-slam.md 5.4): voxels in front of a beam's first strong return are carved free,
// voxels on the arc of a strong return get a small occupied increment spread over the elevation
// aperture, voxels beyond (shadow) are left unknown. Thresholds adapt to the ping's noise floor.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <memory>
#include <unordered_map>
#include <vector>

#include "fusion/voxel_grid.h"
#include "oculus/sonar_image.h"

namespace serdp {
class YamlWriter;
}

namespace serdp::fusion {

struct AcousticOptions {
  double min_range = 0.15;          // m; near-field ringing is ignored
  float log_odds_free = -0.4f;      // per ping for a carved voxel
  float log_odds_occupied = 0.75f;  // per ping for a whole elevation arc, divided among its cells
  // Detection: a sample is a strong return when it exceeds the ping's noise floor (lower
  // quartile + floor_sigma * 1.4826 * MAD of the lower half) or, CFAR-style, cfar_scale times
  // the mean of the cfar_train cells in front of it (after cfar_guard guard cells).
  double floor_sigma = 6.0;
  int cfar_train = 12;
  int cfar_guard = 3;
  double cfar_scale = 4.0;
  // A strong return is a run of at least min_run_bins strong bins along the beam: the echo of a
  // surface spans the pulse (3+ bins at 2.8 mm), speckle on the noise floor mostly one bin.
  int min_run_bins = 3;
  // Only the central part of the aperture carves: the beam pattern falls off at the edges,
  // where a real surface may return too weakly to be detected.
  double carve_aperture_fraction = 0.95;
  double free_margin_voxels = 1.5;  // carving stops this far in front of the first return
  // Elevation ambiguity (Guerneve-style carving): a voxel carved by at least known_free_pings
  // pings whose sonar log-odds is below known_free_log_odds is known free water. A return arc
  // through it is explained by the other cells of the arc (a closer or farther surface), so it
  // gets no occupied increment, and the arc's increment is spread over the cells not known free
  // only (the per-cell increment grows by total / unresolved cells of the arc, at most
  // max_arc_boost times). 0 known_free_pings disables this (the plain recipe).
  int known_free_pings = 1;
  float known_free_log_odds = 0.0f;
  double max_arc_boost = 2.0;
  int arc_beam_window = 3;  // beams either side pooled when counting an arc's cells
  // Acoustic shadow: an arc cell behind a confident camera surface along the straight line from
  // the sonar (nearer by more than shadow_margin_voxels, within +-1 beam and the same one of
  // shadow_elevation_bins across the aperture) is treated like known free water for this ping:
  // the sound cannot reach it, so the return came from the arc's other cells. Without it the
  // floor's returns fill the ground below the floor, which no ping can carve. A margin of 4
  // voxels keeps most of what the sonar gives on faces the cameras missed (2: the floor in front
  // of an object shadows its base). Integrate the depth maps before the pings for it to act.
  bool shadow_from_vision = true;
  int shadow_elevation_bins = 24;
  double shadow_margin_voxels = 4.0;
  // The sonar's own surfaces (voxels its log-odds already holds occupied, above
  // self_shadow_log_odds) cast the same shadow in each ping: without it the floor's return arcs
  // fill the ground below the floor wherever no camera looked (sim tank, GT poses: sonar alone
  // 0.511 -> 0.534 mean object IoU). Shadowed arc cells get no update (unknown, as a shadow is).
  bool shadow_from_sonar = true;
  float self_shadow_log_odds = 0.4f;
  // The sonar's own surfaces shadow arc cells this far behind them (voxels). They are the band
  // the elevation arcs leave around a surface; a smaller margin thins the band's far side (the
  // ground 1-4 cm below the floor where no camera looked): 2 gives sonar alone 0.534 -> 0.541
  // per object and the demo scene +0.002, but costs the cinderblock fused 0.02 (GT poses).
  double self_shadow_margin_voxels = 4.0;
  // Elevation from consistency (two passes, RunPipeline): pass 1 integrates every ping as
  // above; pass 2 integrates them again into a cleared sonar model, each return's increment
  // spread along its arc in proportion to w = exp(support_gain * pass-1 sonar log-odds) x
  // support_camera_hit where a confident camera surface is (x support_camera_water where good
  // depth maps saw only water), normalised over the arc's unresolved cells (pooled over
  // arc_beam_window beams) and at most support_max_share times the arc's mean share. Cells
  // consistent with other pings and with the cameras get the evidence; the rest of the arc
  // gets less than its even share. 0 passes = off (one pass, as before).
  int support_passes = 0;
  double support_gain = 1.0;
  double support_camera_hit = 1.0;
  double support_camera_water = 1.0;
  double support_max_share = 8.0;
  // Elevation from the echo's shape ("Issue 20, sixth pass"). Per beam, the
  // first return is taken as a locally planar surface entering the fan at its lower aperture
  // edge and the end of that contiguous run (gaps up to echo_plane_gap_bins) as where it leaves
  // at the upper edge: the beam pattern is 0.5 at the edges and zero outside. Each bin of the
  // run then has one predicted elevation; its arc cells within echo_plane_tolerance_voxels of it
  // get the arc's evidence, the rest echo_plane_off_weight of their share (normalised like the
  // support, at most support_max_share x the even share; 0 measured best: 0.1 and 0.3 cost the
  // demo 0.002 and 0.005). Runs shorter than
  // echo_plane_min_span_voxels in range, or whose range would not grow along the plane, are
  // spread evenly as before.
  bool echo_plane = true;
  int echo_plane_gap_bins = 4;
  double echo_plane_min_span_voxels = 3.0;
  double echo_plane_tolerance_voxels = 1.0;
  double echo_plane_off_weight = 0.0;
  bool parallel = true;
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};

struct BeamDetections {
  std::vector<uint8_t> strong;    // n_ranges * n_beams, 1 = strong return
  std::vector<int> first_return;  // per beam, range bin or -1
  float noise_floor = 0;          // median
  float threshold = 0;            // global detection threshold
};

struct PingUpdateStats {
  int beams_with_return = 0;
  size_t voxels_free = 0;
  size_t voxels_occupied = 0;
  size_t voxels_explained = 0;  // on a return arc but known free: no occupied increment
  size_t voxels_shadowed = 0;   // on a return arc but behind a camera surface: no increment
  size_t voxels_considered = 0;
  float noise_floor = 0;
  float threshold = 0;
};

// Pings must have at least 2 ranges and 2 beams and an elevation aperture in (0, 180) deg (the
// ping's own, oculus::ToSonarImage sets it); InvalidArgument otherwise.
BeamDetections DetectReturns(const oculus::SonarImage& image, const AcousticOptions& options);

// The strongest return above the detection threshold of every beam_stride-th beam, beyond
// options.min_range: the scene rather than near-field clutter (working-volume estimates).
struct StrongestReturn {
  int beam = 0;
  double range = 0;  // m
};
std::vector<StrongestReturn> StrongestReturns(const oculus::SonarImage& image, const BeamDetections& detections,
                                              const AcousticOptions& options, int beam_stride);

// The sonar log-odds of a grid after a first pass (per allocated block), the support of
// AcousticOptions::support_passes.
class SonarSupport {
 public:
  explicit SonarSupport(const VoxelGrid& grid);
  // Log-odds of the block's voxels (key of its first voxel), nullptr when it had no block.
  const float* Block(const VoxelKey& block_key) const;

 private:
  std::unordered_map<VoxelKey, std::unique_ptr<std::array<float, VoxelGrid::kBlockVoxels>>, VoxelKeyHash> blocks_;
};

class AcousticIntegrator {
 public:
  // bounds: the working volume in the world frame; nothing outside it is touched.
  AcousticIntegrator(VoxelGrid& grid, const AcousticOptions& options, const Eigen::AlignedBox3d& bounds);
  PingUpdateStats Integrate(const oculus::SonarImage& image, const Eigen::Isometry3d& world_from_sonar);
  // Pass 2 of AcousticOptions::support_passes: arcs are spread by this support (nullptr: evenly).
  void SetSupport(const SonarSupport* support) { support_ = support; }
  // Counts shadowed voxels into *log (nullptr: off, the default; costs a serial pass per ping).
  void SetShadowLog(ShadowLog* log) { shadow_log_ = log; }

 private:
  ShadowLog* shadow_log_ = nullptr;
  const SonarSupport* support_ = nullptr;
  VoxelGrid& grid_;
  AcousticOptions options_;
  Eigen::AlignedBox3d bounds_;
};

}  // namespace serdp::fusion
