#include "calib/camera_sonar.h"

#include <Eigen/Dense>
#include <ceres/ceres.h>
#include <ceres/covariance.h>
#include <ceres/rotation.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/error_kinds.h"
#include "core/yaml.h"

namespace serdp::calib {

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

double WrapPi(double a) { return std::atan2(std::sin(a), std::cos(a)); }

// Rows of A h = B (section 4.2.1). With m = (x_s, z_s, 1) (eq. 4.7) and H m = R^T(m' - t),
// m' = (x_s, 0, z_s), a point X_c of the target seen at m satisfies w^T H m = w^T X_c for
// every direction w. The report's eq. 4.8 is w = n (the plane, N = n d; rows here are
// divided by |N| so each residual is a metric point-to-plane distance). With the reflector
// at a known point of the plane, the in-plane axes w = u, v add two rows per observation.
std::vector<Eigen::Vector3d> RowDirections(const TargetObservation& o, bool point) {
  if (!point) return {o.PlaneNormalInCamera()};
  return {o.PlaneNormalInCamera(), o.R_cam_target.col(0), o.R_cam_target.col(1)};
}

void BuildSystem(const std::vector<TargetObservation>& obs, bool point, Eigen::MatrixXd* a, Eigen::VectorXd* b) {
  const Eigen::Index per = point ? 3 : 1;
  const auto n = static_cast<Eigen::Index>(obs.size());
  a->resize(n * per, 9);
  b->resize(n * per);
  Eigen::Index row = 0;
  for (const auto& o : obs) {
    const Eigen::Vector3d m(o.range * std::sin(o.bearing), o.range * std::cos(o.bearing), 1.0);
    const Eigen::Vector3d xc = o.ReflectorInCamera();
    for (const Eigen::Vector3d& w : RowDirections(o, point)) {
      for (int r = 0; r < 3; ++r) a->block<1, 3>(row, 3 * r) = w[r] * m.transpose();
      (*b)[row] = w.dot(xc);
      ++row;
    }
  }
}

struct SonarResidual {
  Eigen::Vector3d y;  // R0 * reflector in camera
  double range, bearing, sigma_r, sigma_b, half_ap, sigma_ap, sigma_el;

  template <typename T>
  bool operator()(const T* w, const T* t, T* res) const {
    using std::abs;
    using std::atan2;
    using std::sqrt;
    const T yy[3] = {T(y.x()), T(y.y()), T(y.z())};
    T p[3];
    ceres::AngleAxisRotatePoint(w, yy, p);
    for (int k = 0; k < 3; ++k) p[k] += t[k];
    const T horiz = sqrt(p[0] * p[0] + p[2] * p[2]);
    const T rng = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    T db = atan2(p[0], p[2]) - T(bearing);
    if (db > T(M_PI)) db -= T(2 * M_PI);
    if (db < T(-M_PI)) db += T(2 * M_PI);
    const T el = atan2(-p[1], horiz);
    res[0] = (rng - T(range)) / T(sigma_r);
    res[1] = db / T(sigma_b);
    // Elevation is unobserved: free inside the aperture (penalised outside it), or near the
    // beam axis when the pose was taken at the return's peak.
    res[2] = abs(el) > T(half_ap) ? (abs(el) - T(half_ap)) / T(sigma_ap) : T(0);
    res[3] = sigma_el > 0 ? el / T(sigma_el) : T(0);
    return true;
  }
};

void FillReport(const TargetObservation& o, const SonarExtrinsic& e, double aperture, ObservationReport* r) {
  const Eigen::Vector3d p = e.ToSonar(o.ReflectorInCamera());
  const SonarPolar s = SonarCartesianToPolar(p);
  r->range_residual_m = s.range - o.range;
  r->bearing_residual_rad = WrapPi(s.bearing - o.bearing);
  r->elevation_rad = s.elevation;
  r->transfer_error_m = TransferError(o, e, aperture);
}

}  // namespace

void CameraSonarOptions::Validate() const {
  SERDP_CHECK_ARG(elevation_aperture_rad > 0 && elevation_aperture_rad < M_PI,
                  "elevation aperture must be in (0, 180) deg, got ", elevation_aperture_rad / kDeg);
  SERDP_CHECK_ARG(sigma_range_m > 0 && sigma_bearing_rad > 0, "sonar sigmas must be positive");
  SERDP_CHECK_ARG(max_pnp_rms_px > 0, "max_pnp_rms_px must be positive, got ", max_pnp_rms_px);
  SERDP_CHECK_ARG(max_transfer_error_m > 0, "max_transfer_error_m must be positive, got ", max_transfer_error_m);
  SERDP_CHECK_ARG(elevation_sigma_rad >= 0, "elevation_sigma_rad must be >= 0, got ", elevation_sigma_rad);
  SERDP_CHECK_ARG(min_observations >= 9, "min_observations must be >= 9 (h has 9 unknowns), got ", min_observations);
  SERDP_CHECK_ARG(min_normal_spread_deg >= 0, "min_normal_spread_deg must be >= 0");
  SERDP_CHECK_ARG(min_rcond > 0 && min_rcond < 1, "min_rcond must be in (0, 1)");
  SERDP_CHECK_ARG(max_iterations > 0, "max_iterations must be positive");
}

void CameraSonarOptions::Describe(YamlWriter& y) const {
  y.Field("linear_model", linear_model == LinearModel::kPlane ? "plane" : "reflector_point");
  y.Field("elevation_aperture_rad", elevation_aperture_rad);
  y.Field("sigma_range_m", sigma_range_m);
  y.Field("sigma_bearing_rad", sigma_bearing_rad);
  y.Field("max_pnp_rms_px", max_pnp_rms_px);
  y.Field("max_transfer_error_m", max_transfer_error_m);
  y.Field("elevation_sigma_rad", elevation_sigma_rad);
  y.Field("linear_refit_translation", linear_refit_translation);
  y.Field("min_observations", min_observations);
  y.Field("min_normal_spread_deg", min_normal_spread_deg);
  y.Field("min_rcond", min_rcond);
  y.Field("max_residual_sigmas", max_residual_sigmas);
  y.Field("refine", refine);
  y.Field("max_iterations", max_iterations);
  y.Field("scale_covariance", scale_covariance);
}

double RotationAngle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

double TransferError(const TargetObservation& o, const SonarExtrinsic& e, double aperture) {
  const Eigen::Vector3d p = e.ToSonar(o.ReflectorInCamera());
  // The arc of possible reflector positions lies in the vertical half-plane at the bearing.
  const Eigen::Vector3d u(std::sin(o.bearing), 0, std::cos(o.bearing));
  const double phi = std::clamp(std::atan2(-p.y(), p.dot(u)), -aperture / 2, aperture / 2);
  return (p - SonarPolarToCartesian({o.range, o.bearing, phi})).norm();
}

void CheckObservability(const std::vector<TargetObservation>& obs, const CameraSonarOptions& options) {
  options.Validate();
  const int n = static_cast<int>(obs.size());
  SERDP_CHECK_THROW(n >= options.min_observations, InvalidData, "camera-sonar calibration needs at least ",
                    options.min_observations,
                    " independent target observations (board pose in the camera + reflector in the sonar); got ", n,
                    ": move the target through more distinct poses");
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  for (const auto& o : obs) {
    const Eigen::Vector3d nrm = o.PlaneNormalInCamera().normalized();
    s += nrm * nrm.transpose();
  }
  s /= n;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(s);  // ascending eigenvalues
  const double spread2 = std::asin(std::sqrt(std::max(0.0, es.eigenvalues()[1]))) / kDeg;
  const double spread3 = std::asin(std::sqrt(std::max(0.0, es.eigenvalues()[0]))) / kDeg;
  SERDP_CHECK_THROW(spread2 >= options.min_normal_spread_deg, InvalidData,
                    "target planes are nearly parallel (normals spread ", spread2,
                    " deg, need >= ", options.min_normal_spread_deg,
                    " deg): tilt the board about both its horizontal and vertical axes between poses");
  SERDP_CHECK_THROW(spread3 >= options.min_normal_spread_deg, InvalidData,
                    "target normals do not span 3-D (out-of-plane spread ", spread3,
                    " deg, need >= ", options.min_normal_spread_deg,
                    " deg): the board was tilted about one axis only; tilt it about the other axis too");
  Eigen::MatrixXd a;
  Eigen::VectorXd b;
  BuildSystem(obs, false, &a, &b);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a);
  const auto& sv = svd.singularValues();
  const double rcond = sv[0] > 0 ? sv[8] / sv[0] : 0;
  SERDP_CHECK_THROW(rcond >= options.min_rcond, InvalidData, "the ", n,
                    " observations are not 9 linearly independent constraints (A has reciprocal condition ", rcond,
                    " < ", options.min_rcond, "): spread the reflector over range and bearing and vary the board tilt");
}

SonarExtrinsic SolveLinear(const std::vector<TargetObservation>& obs, const CameraSonarOptions& options) {
  CheckObservability(obs, options);
  Eigen::MatrixXd a;
  Eigen::VectorXd b;
  const bool point = options.linear_model == LinearModel::kReflectorPoint;
  BuildSystem(obs, point, &a, &b);
  // h = A^+ B (eq. 4.10), H row-major (eq. 4.9).
  const Eigen::VectorXd h = a.jacobiSvd(Eigen::ComputeThinU | Eigen::ComputeThinV).solve(b);
  Eigen::Matrix3d hm;
  hm << h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8];
  // H = R^T [e1 e3 -t]: H1 = R^T e1, H2 = R^T e3, H3 = -R^T t, so R^T = [H1, H2 x H1, H2]
  // (eq. 4.11), projected onto SO(3) because the 9 entries were solved independently.
  Eigen::Matrix3d rt;
  rt.col(0) = hm.col(0);
  rt.col(1) = -hm.col(0).cross(hm.col(1));
  rt.col(2) = hm.col(1);
  SonarExtrinsic e;
  e.R = NearestRotation(rt).transpose();
  e.t = -e.R * hm.col(2);
  if (options.linear_refit_translation) {
    // With R fixed the same rows are linear in t alone: (R w).t = (R w).m' - w.X_c;
    // 3 unknowns instead of the 3 loosely coupled entries of H3.
    Eigen::MatrixXd at(a.rows(), 3);
    Eigen::VectorXd bt(a.rows());
    Eigen::Index row = 0;
    for (const auto& o : obs) {
      const Eigen::Vector3d ms(o.range * std::sin(o.bearing), 0, o.range * std::cos(o.bearing));
      for (const Eigen::Vector3d& w : RowDirections(o, point)) {
        const Eigen::Vector3d ws = e.R * w;
        at.row(row) = ws.transpose();
        bt[row] = ws.dot(ms) - w.dot(o.ReflectorInCamera());
        ++row;
      }
    }
    e.t = at.colPivHouseholderQr().solve(bt);
  }
  return e;
}

SonarExtrinsic RelinearizeElevations(const std::vector<TargetObservation>& obs, const SonarExtrinsic& start,
                                     const CameraSonarOptions& options, int max_iterations) {
  options.Validate();
  const double half = options.elevation_aperture_rad / 2;
  SonarExtrinsic e = start;
  const auto n = static_cast<Eigen::Index>(obs.size());
  for (int it = 0; it < max_iterations; ++it) {
    // Each reflector at the elevation the current estimate gives it (inside the aperture):
    // then w^T R^T (m' - t) = w^T X_c is linear in R^T and R^T t (12 unknowns).
    Eigen::MatrixXd a(3 * n, 12);
    Eigen::VectorXd b(3 * n);
    std::vector<Eigen::Vector3d> ms(obs.size());
    Eigen::Index row = 0;
    for (size_t i = 0; i < obs.size(); ++i) {
      const auto& o = obs[i];
      const double phi = std::clamp(SonarCartesianToPolar(e.ToSonar(o.ReflectorInCamera())).elevation, -half, half);
      ms[i] = SonarPolarToCartesian({o.range, o.bearing, phi});
      for (const Eigen::Vector3d& w : RowDirections(o, true)) {
        for (int j = 0; j < 3; ++j) {
          a.block<1, 3>(row, 3 * j) = w[j] * ms[i].transpose();
          a(row, 9 + j) = -w[j];
        }
        b[row] = w.dot(o.ReflectorInCamera());
        ++row;
      }
    }
    const Eigen::VectorXd x = a.colPivHouseholderQr().solve(b);
    Eigen::Matrix3d rt;
    rt << x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8];
    SonarExtrinsic next;
    next.R = NearestRotation(rt).transpose();
    // With R fixed, t is the mean offset (the three row directions span 3-D).
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < obs.size(); ++i) sum += ms[i] - next.R * obs[i].ReflectorInCamera();
    next.t = sum / static_cast<double>(obs.size());
    const double dt = (next.t - e.t).norm(), dr = RotationAngle(next.R, e.R);
    e = next;
    if (dt < 1e-6 && dr < 1e-7) break;
  }
  return e;
}

CameraSonarResult CalibrateCameraSonar(const std::vector<TargetObservation>& obs, const CameraSonarOptions& options) {
  options.Validate();
  CameraSonarResult res;
  res.num_input = static_cast<int>(obs.size());
  res.observations.resize(obs.size());
  std::vector<size_t> idx;
  for (size_t i = 0; i < obs.size(); ++i) {
    auto& r = res.observations[i];
    r.frame = obs[i].frame;
    if (!(obs[i].range > 0)) {
      r.reason = "no sonar range";
    } else if (obs[i].pnp_rms_px > options.max_pnp_rms_px) {
      r.reason = detail::Concat("target reprojection RMS ", obs[i].pnp_rms_px, " px > ", options.max_pnp_rms_px);
    } else {
      idx.push_back(i);
    }
  }
  auto subset = [&] {
    std::vector<TargetObservation> s;
    for (size_t i : idx) s.push_back(obs[i]);
    return s;
  };
  std::vector<TargetObservation> acc = subset();
  SonarExtrinsic start;  // refinement start: the linear solution with re-linearised elevations
  try {
    res.linear = SolveLinear(acc, options);
    start = RelinearizeElevations(acc, res.linear, options);
    // The report's gate: drop observations that the linear solution cannot transfer. Gated
    // with whichever of the two linear solutions transfers the median observation better
    // (the re-linearisation helps off-centre reflectors but can be pulled by gross outliers).
    auto median_transfer = [&](const SonarExtrinsic& e) {
      std::vector<double> v;
      for (size_t i : idx) v.push_back(TransferError(obs[i], e, options.elevation_aperture_rad));
      std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
      return v[v.size() / 2];
    };
    const SonarExtrinsic gate = median_transfer(start) < median_transfer(res.linear) ? start : res.linear;
    std::vector<size_t> kept;
    for (size_t i : idx) {
      const double err = TransferError(obs[i], gate, options.elevation_aperture_rad);
      if (err > options.max_transfer_error_m)
        res.observations[i].reason =
            detail::Concat("transfer error ", err, " m > ", options.max_transfer_error_m, " m (linear solution)");
      else
        kept.push_back(i);
    }
    if (kept.size() != idx.size()) {
      spdlog::info("transfer gate dropped {} of {} observations; re-solving", idx.size() - kept.size(), idx.size());
      idx = kept;
      acc = subset();
      res.linear = SolveLinear(acc, options);
      start = RelinearizeElevations(acc, res.linear, options);
    }
  } catch (const InvalidArgument& e) {
    throw InvalidData(
        detail::Concat(e.what(), " [", acc.size(), " of ", obs.size(), " observations passed the gates]"));
  }
  for (size_t i : idx) res.observations[i].accepted = true;
  res.num_accepted = static_cast<int>(idx.size());
  res.refined = options.refine ? start : res.linear;

  // Refine; then drop observations whose residual exceeds max_residual_sigmas (a reflector
  // detection caught on the board's own return) and refine again.
  for (size_t round = 0; round <= obs.size(); ++round) {
    if (options.refine) {
      const Eigen::Matrix3d r0 = start.R;
      double w[3] = {0, 0, 0};
      double t[3] = {start.t.x(), start.t.y(), start.t.z()};
      ceres::Problem problem;
      for (const auto& o : acc) {
        auto* f = new SonarResidual{r0 * o.ReflectorInCamera(),
                                    o.range,
                                    o.bearing,
                                    options.sigma_range_m,
                                    options.sigma_bearing_rad,
                                    options.elevation_aperture_rad / 2,
                                    0.05 * kDeg,
                                    options.elevation_sigma_rad};
        // Cauchy loss (scale 3 sigma): a detection caught on the board return must not bend the fit
        // before the residual gate can see it.
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SonarResidual, 4, 3, 3>(f), new ceres::CauchyLoss(3.0),
                                 w, t);
      }
      ceres::Solver::Options so;
      so.max_num_iterations = options.max_iterations;
      so.linear_solver_type = ceres::DENSE_QR;
      so.logging_type = ceres::SILENT;
      so.function_tolerance = 1e-12;
      so.parameter_tolerance = 1e-12;
      ceres::Solver::Summary summary;
      ceres::Solve(so, &problem, &summary);
      if (!summary.IsSolutionUsable()) throw Error("camera-sonar refinement failed: " + summary.message);
      const Eigen::Vector3d wv(w[0], w[1], w[2]);
      const Eigen::Matrix3d dr = wv.norm() > 0 ? Eigen::AngleAxisd(wv.norm(), wv.normalized()).toRotationMatrix()
                                               : Eigen::Matrix3d::Identity();
      res.refined.R = dr * r0;
      res.refined.t = Eigen::Vector3d(t[0], t[1], t[2]);
      const int dof = (options.elevation_sigma_rad > 0 ? 3 : 2) * res.num_accepted - 6;
      res.variance_factor = dof > 0 ? 2.0 * summary.final_cost / dof : 1.0;
      spdlog::info("camera-sonar refinement: {} iterations, cost {:.4g} -> {:.4g}, variance factor {:.3f}",
                   summary.iterations.size(), summary.initial_cost, summary.final_cost, res.variance_factor);

      ceres::Covariance::Options co;
      co.algorithm_type = ceres::DENSE_SVD;
      ceres::Covariance cov(co);
      std::vector<std::pair<const double*, const double*>> blocks = {{w, w}, {w, t}, {t, t}};
      if (cov.Compute(blocks, &problem)) {
        Eigen::Matrix<double, 6, 6, Eigen::RowMajor> c;
        cov.GetCovarianceMatrix({w, t}, c.data());
        res.covariance = c;
        if (options.scale_covariance) res.covariance *= res.variance_factor;
      } else {
        spdlog::warn("camera-sonar covariance could not be computed (rank-deficient Jacobian)");
      }
    }
    if (!options.refine || options.max_residual_sigmas <= 0) break;
    // Drop only the worst observation per round: one gross outlier (a detection caught on the
    // board's own return) inflates the others' residuals until it is gone.
    double worst_k = 0;
    size_t worst = 0;
    for (size_t i : idx) {
      ObservationReport r;
      FillReport(obs[i], res.refined, options.elevation_aperture_rad, &r);
      const double k = std::max(std::abs(r.range_residual_m) / options.sigma_range_m,
                                std::abs(r.bearing_residual_rad) / options.sigma_bearing_rad);
      if (k > worst_k) {
        worst_k = k;
        worst = i;
      }
    }
    if (worst_k <= options.max_residual_sigmas) break;
    res.observations[worst].accepted = false;
    res.observations[worst].reason =
        detail::Concat("residual ", worst_k, " sigma > ", options.max_residual_sigmas, " after refinement");
    std::vector<size_t> kept;
    for (size_t i : idx)
      if (i != worst) kept.push_back(i);
    spdlog::info("residual gate dropped frame {} ({:.1f} sigma) of {} observations; refining again", obs[worst].frame,
                 worst_k, idx.size());
    idx = kept;
    acc = subset();
    try {
      res.linear = SolveLinear(acc, options);
      start = RelinearizeElevations(acc, res.linear, options);
    } catch (const InvalidArgument& e) {
      throw InvalidData(
          detail::Concat(e.what(), " [", acc.size(), " of ", obs.size(), " observations passed the gates]"));
    }
    res.refined = start;
    res.num_accepted = static_cast<int>(idx.size());
  }

  double sr = 0, sb = 0;
  for (size_t i = 0; i < obs.size(); ++i) {
    FillReport(obs[i], res.refined, options.elevation_aperture_rad, &res.observations[i]);
    if (res.observations[i].accepted) {
      sr += res.observations[i].range_residual_m * res.observations[i].range_residual_m;
      sb += res.observations[i].bearing_residual_rad * res.observations[i].bearing_residual_rad;
    }
  }
  res.rms_range_m = std::sqrt(sr / res.num_accepted);
  res.rms_bearing_rad = std::sqrt(sb / res.num_accepted);
  return res;
}

}  // namespace serdp::calib
