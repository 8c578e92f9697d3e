// Sonar returns projected into the camera, and the reflector found in a rendered sonar image.
#include "calib/projection.h"

#include <gtest/gtest.h>

#include <random>

#include "calib/camera_sonar.h"
#include "calib_sim.h"
#include "core/error.h"

namespace serdp::calib {
namespace {

using test::kDeg;

// A polar image (rows = ranges, cols = beams) of a point reflector: the sonar's point
// spread (about 1.5 range bins x 1 beam), speckle background, 8-bit like the Oculus.
SonarImage RenderReflector(double range, double bearing, unsigned seed) {
  SonarImage s;
  const int beams = 256, rows = 800;
  s.range_resolution = 0.0025;
  for (int b = 0; b < beams; ++b) s.bearings.push_back((-30.0 + 60.0 * b / (beams - 1)) * kDeg);
  s.n_ranges = rows;
  s.n_beams = beams;
  s.intensity.resize(static_cast<size_t>(rows) * beams);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> speckle(0, 25);
  const double beam_step = 60.0 / (beams - 1) * kDeg;
  for (int r = 0; r < rows; ++r)
    for (int b = 0; b < beams; ++b) {
      const double dr = (s.RangeOfRow(r) - range) / (1.5 * s.range_resolution);
      const double db = (s.bearings[static_cast<size_t>(b)] - bearing) / beam_step;
      const double v = speckle(rng) + 220.0 * std::exp(-0.5 * (dr * dr + db * db));
      s.at(r, b) = static_cast<uchar>(std::min(255.0, v));  // 8-bit values
    }
  return s;
}

TEST(Projection, FindsReflectorInSonarImage) {
  const SonarImage s = RenderReflector(1.234, 7.3 * kDeg, 1);
  ReflectorSearchOptions o;
  o.expected_range_m = 1.3;
  const auto d = FindReflector(s, o);
  ASSERT_TRUE(d.has_value());
  EXPECT_NEAR(d->range, 1.234, 0.0025);
  EXPECT_NEAR(d->bearing, 7.3 * kDeg, 0.1 * kDeg);
  // Nothing stands out in pure speckle.
  SonarImage empty = s;
  cv::Mat noise(empty.n_ranges, empty.n_beams, CV_8U);
  cv::randu(noise, 0, 25);
  cv::Mat view = empty.Mat();  // same size and type: convertTo writes into the image
  noise.convertTo(view, CV_32F);
  EXPECT_FALSE(FindReflector(empty, o).has_value());
}

TEST(Projection, SimulatedReflectorLandsOnItsImagePosition) {
  // Calibrate from simulated observations whose sonar side comes from rendered sonar images,
  // then project a new reflector on the centre line: it must land within 3 px of the pixel
  // where the camera sees it.
  test::SimScene scene;
  scene.min_range = 0.6;
  scene.max_range = 1.6;
  scene.peak_elevation_sigma = 0.1 * kDeg;
  auto obs = test::SimulateObservations(scene, 30, 21);
  for (size_t i = 0; i < obs.size(); ++i) {
    const SonarPolar truth = SonarCartesianToPolar(scene.truth.ToSonar(obs[i].ReflectorInCamera()));
    ReflectorSearchOptions ro;
    ro.expected_range_m = obs[i].ReflectorInCamera().norm();
    const auto d = FindReflector(RenderReflector(truth.range, truth.bearing, static_cast<unsigned>(i)), ro);
    ASSERT_TRUE(d.has_value()) << i;
    obs[i].range = d->range;
    obs[i].bearing = d->bearing;
  }
  CameraSonarOptions co;
  co.elevation_sigma_rad = 0.1 * kDeg;
  co.sigma_range_m = 0.002;
  co.sigma_bearing_rad = 0.1 * kDeg;
  const CameraSonarResult res = CalibrateCameraSonar(obs, co);

  double worst = 0;
  int inside = 0;
  for (const double range : {0.8, 1.1, 1.4})
    for (const double bearing : {-15 * kDeg, 0.0, 12 * kDeg}) {
      const Eigen::Vector3d p_cam = scene.truth.ToCamera(SonarPolarToCartesian({range, bearing, 0.0}));
      const Eigen::Vector2d truth_px = scene.cam.Project(p_cam);
      if (!(truth_px.x() >= 0 && truth_px.y() >= 0 && truth_px.x() < scene.cam.width &&
            truth_px.y() < scene.cam.height))
        continue;
      ++inside;
      const SonarImage img = RenderReflector(range, bearing, 99);
      // The reflector (sub-cell centroid) drawn on the centre line of the aperture.
      ReflectorSearchOptions ro;
      const auto d = FindReflector(img, ro);
      ASSERT_TRUE(d.has_value());
      const auto px = ProjectSonarPoint({d->range, d->bearing, 0.0}, scene.cam, res.refined);
      ASSERT_TRUE(px.has_value());
      const double err = (*px - truth_px).norm();
      worst = std::max(worst, err);
      EXPECT_LT(err, 3.0) << "range " << range << " bearing " << bearing / kDeg;
      // The thresholded cells of the image land around it: the brightest one within a beam
      // spacing (60/255 deg, about 6 px here) of the true pixel.
      ProjectionOptions po;
      po.threshold = 150;
      const auto returns = ProjectSonarReturns(img, scene.cam, res.refined, po);
      ASSERT_FALSE(returns.empty());
      const auto best = std::max_element(returns.begin(), returns.end(),
                                         [](const auto& a, const auto& b) { return a.intensity < b.intensity; });
      EXPECT_LT((best->centre - truth_px).norm(), 3.0 + 60.0 / 255 * kDeg * scene.cam.fx);
      // Aperture bounds straddle the centre line vertically (upper is higher in the image).
      ASSERT_TRUE(best->upper_valid && best->lower_valid);
      EXPECT_LT(best->upper.y(), best->centre.y());
      EXPECT_GT(best->lower.y(), best->centre.y());
    }
  EXPECT_GE(inside, 6);
  std::printf("worst projection error %.2f px\n", worst);
}

TEST(Projection, RangeLimitsAndThresholdSelectCells) {
  test::SimScene scene;
  SonarImage img = RenderReflector(1.0, 0.0, 3);
  ProjectionOptions po;
  po.threshold = 200;
  const size_t n = ProjectSonarReturns(img, scene.cam, scene.truth, po).size();
  EXPECT_GT(n, 0u);
  po.max_range_m = 0.9;  // Fig. 4.3 style near-only display
  EXPECT_EQ(ProjectSonarReturns(img, scene.cam, scene.truth, po).size(), 0u);
  po.max_range_m = 2;
  po.threshold = 256;
  EXPECT_EQ(ProjectSonarReturns(img, scene.cam, scene.truth, po).size(), 0u);
  po.threshold = 0;
  po.keep_outside_image = true;
  EXPECT_EQ(ProjectSonarReturns(img, scene.cam, scene.truth, po).size(),
            img.intensity.size() - 1 * static_cast<size_t>(img.n_beams));  // row 0: r=0
  cv::Mat canvas(scene.cam.height, scene.cam.width, CV_8UC3, cv::Scalar::all(0));
  po.threshold = 200;
  po.keep_outside_image = false;
  DrawProjection(&canvas, ProjectSonarReturns(img, scene.cam, scene.truth, po));
  EXPECT_GT(cv::countNonZero(canvas.reshape(1)), 0);
  po.min_range_m = 3;
  EXPECT_THROW(po.Validate(), InvalidArgument);
}

}  // namespace
}  // namespace serdp::calib
