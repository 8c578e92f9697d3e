// Camera-to-sonar extrinsic from simulated observations with a known truth: board poses in
// the camera from noisy corners (solvePnP), reflector range/bearing with noise, elevation lost.
#include "calib/camera_sonar.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calib_sim.h"
#include "core/error.h"

namespace serdp::calib {
namespace {

using test::kDeg;
using ::testing::HasSubstr;

struct Errors {
  double t_mm, r_deg;
};
Errors ErrorsOf(const SonarExtrinsic& e, const SonarExtrinsic& truth) {
  return {(e.t - truth.t).norm() * 1e3, RotationAngle(e.R, truth.R) / kDeg};
}

// Tank geometry of the report (ranges 0.6-1.6 m); every pose is the frame where the
// reflector's return peaks while the target is swept through the beam (elevation on the
// beam axis, 0.1 deg spread), range noise 3 mm + 2.5 mm bins, bearing noise 0.1 deg,
// corner noise 0.3 px.
test::SimScene PeakScene() {
  test::SimScene s;
  s.min_range = 0.6;
  s.max_range = 1.6;
  s.peak_elevation_sigma = 0.1 * kDeg;
  s.range_sigma = 0.003;
  s.bearing_sigma = 0.1 * kDeg;
  return s;
}

CameraSonarOptions PeakOptions(const test::SimScene& s) {
  CameraSonarOptions o;
  o.sigma_range_m = s.range_sigma;
  o.sigma_bearing_rad = s.bearing_sigma;
  o.elevation_sigma_rad = s.peak_elevation_sigma;
  return o;
}

TEST(CameraSonar, LinearAndRefinedRecoverKnownExtrinsic) {
  const test::SimScene scene = PeakScene();
  double sum_lin_t = 0, sum_ref_t = 0, sum_lin_r = 0, sum_ref_r = 0;
  const int kTrials = 10;
  for (int k = 0; k < kTrials; ++k) {
    const auto obs = test::SimulateObservations(scene, 30, 100 + static_cast<unsigned>(k));
    ASSERT_EQ(obs.size(), 30u);
    const CameraSonarResult res = CalibrateCameraSonar(obs, PeakOptions(scene));
    const Errors lin = ErrorsOf(res.linear, scene.truth), ref = ErrorsOf(res.refined, scene.truth);
    std::printf("trial %d: linear %.2f mm %.3f deg, refined %.2f mm %.3f deg, sigma t (%.2f %.2f %.2f) mm\n", k,
                lin.t_mm, lin.r_deg, ref.t_mm, ref.r_deg, res.TranslationSigmaM().x() * 1e3,
                res.TranslationSigmaM().y() * 1e3, res.TranslationSigmaM().z() * 1e3);
    EXPECT_EQ(res.num_accepted, 30);
    EXPECT_LT(lin.t_mm, 5.0) << "trial " << k;
    EXPECT_LT(lin.r_deg, 0.5) << "trial " << k;
    EXPECT_LT(ref.t_mm, 5.0) << "trial " << k;
    EXPECT_LT(ref.r_deg, 0.5) << "trial " << k;
    // The reported uncertainty covers the actual error.
    const Eigen::Vector3d dt = res.refined.t - scene.truth.t;
    for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(dt[i]), 4 * res.TranslationSigmaM()[i] + 1e-4) << "axis " << i;
    EXPECT_LT(res.rms_range_m, 0.006);
    EXPECT_LT(res.rms_bearing_rad, 0.2 * kDeg);
    sum_lin_t += lin.t_mm;
    sum_ref_t += ref.t_mm;
    sum_lin_r += lin.r_deg;
    sum_ref_r += ref.r_deg;
  }
  std::printf("mean over %d trials: linear %.2f mm %.3f deg, refined %.2f mm %.3f deg\n", kTrials, sum_lin_t / kTrials,
              sum_lin_r / kTrials, sum_ref_t / kTrials, sum_ref_r / kTrials);
  // Refined is tighter than linear (on average over the trials; single trials can tie).
  EXPECT_LT(sum_ref_t, sum_lin_t);
  EXPECT_LT(sum_ref_r, sum_lin_r);
}

TEST(CameraSonar, ReportPlaneOnlyEquationIsExactOnTheCentrePlane) {
  test::SimScene s = PeakScene();
  s.peak_elevation_sigma = 1e-9;
  s.pixel_sigma = 0;
  s.range_sigma = 0;
  s.range_resolution = 1e-12;
  s.bearing_sigma = 0;
  const auto obs = test::SimulateObservations(s, 12, 3);
  CameraSonarOptions o;
  o.linear_model = LinearModel::kPlane;
  o.linear_refit_translation = false;  // eq. 4.11 exactly
  const Errors e = ErrorsOf(SolveLinear(obs, o), s.truth);
  EXPECT_LT(e.t_mm, 0.01);
  EXPECT_LT(e.r_deg, 1e-3);
}

TEST(CameraSonar, FreeElevationRefinementBeatsLinearAndReportsWeakAxis) {
  // Reflector anywhere within the 12 deg aperture: the zero-elevation linear solution is
  // biased; the refinement (elevation free within the aperture) recovers x well and says
  // through its covariance that y (and z, through the pitch) are weak.
  test::SimScene s = PeakScene();
  s.peak_elevation_sigma = 0;
  s.range_sigma = 0.001;
  const auto obs = test::SimulateObservations(s, 30, 11);
  CameraSonarOptions o = PeakOptions(s);
  o.elevation_sigma_rad = 0;
  const CameraSonarResult res = CalibrateCameraSonar(obs, o);
  const Errors lin = ErrorsOf(res.linear, s.truth), ref = ErrorsOf(res.refined, s.truth);
  const Eigen::Vector3d dt = res.refined.t - s.truth.t, sig = res.TranslationSigmaM();
  std::printf(
      "free elevation: linear %.2f mm %.3f deg, refined %.2f mm %.3f deg, err (%.2f %.2f %.2f) mm, "
      "sigma (%.2f %.2f %.2f) mm\n",
      lin.t_mm, lin.r_deg, ref.t_mm, ref.r_deg, dt.x() * 1e3, dt.y() * 1e3, dt.z() * 1e3, sig.x() * 1e3, sig.y() * 1e3,
      sig.z() * 1e3);
  EXPECT_LT(ref.t_mm, 0.5 * lin.t_mm);
  EXPECT_LT(std::abs(dt.x()), 0.005);
  EXPECT_GT(sig.y(), sig.x());
  for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(dt[i]), 4 * sig[i]) << "axis " << i;
}

TEST(CameraSonar, GateDropsWrongReflectorDetections) {
  const test::SimScene scene = PeakScene();
  auto obs = test::SimulateObservations(scene, 30, 5);
  // Three sonar detections latched onto something else (e.g. the tank wall), one bad pose.
  obs[3].range += 0.6;
  obs[9].bearing += 25 * kDeg;
  obs[17].range -= 0.4;
  obs[21].pnp_rms_px = 3.0;
  const CameraSonarResult res = CalibrateCameraSonar(obs, PeakOptions(scene));
  for (const auto& r : res.observations)
    if (!r.accepted) std::printf("rejected %d: %s\n", r.frame, r.reason.c_str());
  EXPECT_EQ(res.num_accepted, 26);
  for (int i : {3, 9, 17, 21}) {
    EXPECT_FALSE(res.observations[static_cast<size_t>(i)].accepted) << i;
    EXPECT_FALSE(res.observations[static_cast<size_t>(i)].reason.empty()) << i;
  }
  EXPECT_THAT(res.observations[21].reason, HasSubstr("reprojection"));
  EXPECT_THAT(res.observations[3].reason, HasSubstr("transfer error"));
  const Errors ref = ErrorsOf(res.refined, scene.truth);
  EXPECT_LT(ref.t_mm, 5.0);
  EXPECT_LT(ref.r_deg, 0.5);
}

TEST(CameraSonar, FewerThanNineObservationsIsAClearError) {
  const test::SimScene scene = PeakScene();
  const auto obs = test::SimulateObservations(scene, 8, 1);
  try {
    CalibrateCameraSonar(obs, PeakOptions(scene));
    FAIL() << "expected InvalidArgument";
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("at least 9"));
    EXPECT_THAT(e.what(), HasSubstr("got 8"));
  }
}

TEST(CameraSonar, ParallelTargetPlanesAreAClearError) {
  test::SimScene s = PeakScene();
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> ur(0.7, 1.5), ub(-20 * kDeg, 20 * kDeg);
  std::vector<TargetObservation> same, one_axis;
  while (same.size() < 15) {
    TargetObservation o;
    if (test::MakeObservation(s, {ur(rng), ub(rng), 0.0}, test::Euler(0.1, 0.2, 0.0), rng, &o)) same.push_back(o);
  }
  while (one_axis.size() < 15) {
    TargetObservation o;
    const double a = (static_cast<double>(one_axis.size()) - 7) * 4 * kDeg;
    if (test::MakeObservation(s, {ur(rng), ub(rng), 0.0}, test::Euler(a, 0.0, 0.0), rng, &o)) one_axis.push_back(o);
  }
  try {
    CheckObservability(same, CameraSonarOptions{});
    ADD_FAILURE() << "parallel planes accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("nearly parallel"));
  }
  try {
    CalibrateCameraSonar(one_axis, CameraSonarOptions{});
    ADD_FAILURE() << "single-axis tilts accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("one axis only"));
  }
}

TEST(CameraSonar, OptionsValidate) {
  CameraSonarOptions o;
  o.min_observations = 5;
  EXPECT_THROW(o.Validate(), InvalidArgument);
  o = CameraSonarOptions{};
  o.elevation_aperture_rad = 0;
  EXPECT_THROW(o.Validate(), InvalidArgument);
}

}  // namespace
}  // namespace serdp::calib
