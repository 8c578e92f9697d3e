#pragma once
// Camera-to-sonar extrinsic calibration from a planar target carrying an acoustic
// reflector (docs/calib.md derives the equations). Each observation pairs the target
// pose in the left camera (solvePnP on the chessboard) with the reflector's range and
// bearing in the sonar image; the elevation is lost by the sonar.
//
//   1. Linear solution of seed report section 4.2.1 (after Hurtos et al. 2010): the
//      9-vector h of H = R^T [e1 e3 -t] from A h = B by pseudo-inverse, R and t from H.
//      The formula takes the reflector on the sonar's centre plane (elevation 0), exact
//      when each pose is taken at the peak of the beam pattern (strongest return).
//   2. Gates: the camera-side reprojection error of the target pose (px) and the
//      report's metric transfer error (m) after the linear solution.
//   3. Nonlinear refinement with Ceres over all accepted observations (range and
//      bearing residuals, elevation free within the vertical aperture or, for poses taken
//      at the beam-pattern peak, near zero) and a 6x6 covariance from the Jacobian
//      (ceres::Covariance). With free elevation, t_y and the rotations about the sonar's
//      x and z axes are only weakly observable (a range changes by dy * sin(elevation)):
//      read the covariance.
#include <Eigen/Core>

#include <string>
#include <vector>

#include "core/sonar_geometry.h"
#include "oculus/sonar_image.h"

namespace serdp {
class YamlWriter;
}

namespace serdp::calib {

struct TargetObservation {
  int frame = -1;  // caller's index (video frame), for reports
  // Target pose in the left camera: X_cam = R_cam_target * X_target + t_cam_target.
  Eigen::Matrix3d R_cam_target = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_cam_target = Eigen::Vector3d::Zero();
  double pnp_rms_px = 0;  // chessboard reprojection RMS of that pose
  // Reflector position in the target frame (normally the origin corner, on the plane).
  Eigen::Vector3d reflector_in_target = Eigen::Vector3d::Zero();
  // Reflector as measured in the sonar image.
  double range = 0;    // metres
  double bearing = 0;  // radians, + to starboard

  Eigen::Vector3d ReflectorInCamera() const { return R_cam_target * reflector_in_target + t_cam_target; }
  Eigen::Vector3d PlaneNormalInCamera() const { return R_cam_target.col(2); }
};

enum class LinearModel {
  kPlane,           // eq. 4.8 only: the reflector lies on the target plane (1 row per observation)
  kReflectorPoint,  // plus its known position in the plane (3 rows per observation)
};

struct CameraSonarOptions {
  // Rows of A h = B; both keep the 9-vector h of section 4.2.1.
  LinearModel linear_model = LinearModel::kReflectorPoint;
  // Full vertical (elevation) aperture of the sonar; 12 deg for the M1200d at 2.1 MHz,
  // 20 deg at 1.2 MHz. The reflector must lie within +-aperture/2.
  double elevation_aperture_rad = oculus::kHighFrequencyAperture.ElevationRad();
  // Measurement noise used to weight the refinement (1 sigma).
  double sigma_range_m = 0.005;
  double sigma_bearing_rad = 0.2 * 3.14159265358979323846 / 180.0;
  // Camera-side gate: target poses whose chessboard reprojection RMS exceeds this are dropped.
  double max_pnp_rms_px = 1.0;
  // Report's gate (0.2-0.3 m in the seed report): after the linear solution, observations
  // whose reflector, transferred into the sonar, is farther than this from its measured
  // range/bearing arc are dropped and the linear solution is recomputed.
  double max_transfer_error_m = 0.25;
  // Elevation model of the refinement. 0: unknown, free within +-aperture/2 (any frame in
  // which the reflector is seen). > 0: each observation was taken where the reflector's
  // return peaks, i.e. on the beam axis, with this 1-sigma elevation spread (rad); the
  // linear solution makes the same assumption with sigma 0.
  double elevation_sigma_rad = 0;
  // Re-solve t by least squares with the linear R fixed (false = t = -R H3 as eq. 4.11).
  bool linear_refit_translation = true;
  // Degeneracy guards.
  int min_observations = 9;
  // The target normals must spread by at least this angle about every axis (deg).
  double min_normal_spread_deg = 3.0;
  // Reciprocal condition number of the (row-normalised) A below which A is rank deficient.
  double min_rcond = 1e-6;
  // After the refinement, observations with a range or bearing residual above this many
  // sigmas are dropped and the solution recomputed (<= 0: off).
  double max_residual_sigmas = 5.0;
  // Nonlinear refinement (false = linear only).
  bool refine = true;
  int max_iterations = 100;
  // Scale the covariance by the a-posteriori variance factor (chi2 / dof).
  bool scale_covariance = true;
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};

struct ObservationReport {
  int frame = -1;
  bool accepted = false;
  std::string reason;           // why rejected ("" when accepted)
  double transfer_error_m = 0;  // distance from the measured arc (final extrinsic)
  double range_residual_m = 0;  // predicted - measured (final extrinsic)
  double bearing_residual_rad = 0;
  double elevation_rad = 0;  // elevation of the reflector implied by the final extrinsic
};

struct CameraSonarResult {
  SonarExtrinsic linear;   // section 4.2.1 solution
  SonarExtrinsic refined;  // Ceres refinement (== linear when options.refine is false)
  SonarExtrinsic Best() const { return refined; }
  // Covariance of [rotation (rad, small rotation applied on the sonar side, axes of the
  // sonar frame), translation t (m)]; zero when not refined.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Vector3d RotationSigmaRad() const { return covariance.diagonal().head<3>().cwiseSqrt(); }
  Eigen::Vector3d TranslationSigmaM() const { return covariance.diagonal().tail<3>().cwiseSqrt(); }
  int num_input = 0;
  int num_accepted = 0;
  double rms_range_m = 0;  // over accepted observations, final extrinsic
  double rms_bearing_rad = 0;
  double variance_factor = 1;  // chi2 / dof of the refinement
  std::vector<ObservationReport> observations;
};

// Throws InvalidArgument when the observations cannot determine the extrinsic: fewer than
// options.min_observations, target normals (nearly) parallel or not spanning 3-D, or a
// rank-deficient linear system. The message says what is missing.
void CheckObservability(const std::vector<TargetObservation>& obs, const CameraSonarOptions& options);

// Linear solution (section 4.2.1, zero elevation) on the given observations,
// no gating. Throws InvalidArgument as CheckObservability.
SonarExtrinsic SolveLinear(const std::vector<TargetObservation>& obs, const CameraSonarOptions& options);

// The linear solution again with each reflector at the elevation the current estimate
// implies (clamped to the aperture) instead of 0, iterated: 12 unknowns (R^T and R^T t),
// 3 rows per observation. Removes the zero-elevation bias of SolveLinear when reflectors sit
// off the centre plane; the start of the refinement. No gating.
SonarExtrinsic RelinearizeElevations(const std::vector<TargetObservation>& obs, const SonarExtrinsic& start,
                                     const CameraSonarOptions& options, int max_iterations = 20);

// Distance (m) from the reflector transferred into the sonar to the arc of points at the
// measured range and bearing with elevation within the aperture.
double TransferError(const TargetObservation& o, const SonarExtrinsic& e, double elevation_aperture_rad);

// Gates, linear solution, refinement and uncertainty.
CameraSonarResult CalibrateCameraSonar(const std::vector<TargetObservation>& obs, const CameraSonarOptions& options);

// Rotation angle (rad) between two rotations.
double RotationAngle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

}  // namespace serdp::calib
