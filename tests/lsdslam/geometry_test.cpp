#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include "core/error.h"
#include "lsdslam/camera.h"
#include "lsdslam/lie.h"
#include "lsdslam/options.h"
#include "lsdslam/point_cloud.h"
#include "test_util.h"

namespace serdp::lsdslam {
namespace {

Vector6d RandomTwist(std::mt19937& rng, double scale) {
  std::normal_distribution<double> n(0, scale);
  Vector6d x;
  for (int i = 0; i < 6; ++i) x(i) = n(rng);
  return x;
}
Vector7d RandomSim3Twist(std::mt19937& rng, double scale) {
  std::normal_distribution<double> n(0, scale);
  Vector7d x;
  for (int i = 0; i < 7; ++i) x(i) = n(rng);
  return x;
}

TEST(Geometry, SE3ExpLogRoundTrip) {
  std::mt19937 rng(3);
  for (double scale : {1e-9, 1e-4, 0.3, 1.0}) {
    for (int k = 0; k < 50; ++k) {
      Vector6d xi = RandomTwist(rng, scale);
      if (xi.tail<3>().norm() > 3.0) continue;  // log is unique below pi
      const Vector6d back = SE3::Exp(xi).Log();
      EXPECT_LT((back - xi).norm(), 1e-9 * std::max(1.0, xi.norm())) << scale;
    }
  }
  // Composition and inverse.
  const SE3 a = SE3::Exp(RandomTwist(rng, 0.5)), b = SE3::Exp(RandomTwist(rng, 0.5));
  const Eigen::Vector3d p(0.3, -0.2, 1.1);
  EXPECT_LT(((a * b) * p - a * (b * p)).norm(), 1e-12);
  EXPECT_LT(((a * a.Inverse()).Log()).norm(), 1e-12);
  EXPECT_LT(((a * b).Matrix() - a.Matrix() * b.Matrix()).norm(), 1e-12);
}

TEST(Geometry, Sim3ExpLogRoundTrip) {
  std::mt19937 rng(5);
  for (double scale : {1e-9, 1e-7, 1e-4, 0.3, 0.8}) {
    for (int k = 0; k < 50; ++k) {
      Vector7d xi = RandomSim3Twist(rng, scale);
      if (xi.segment<3>(3).norm() > 3.0) continue;
      const Vector7d back = Sim3::Exp(xi).Log();
      EXPECT_LT((back - xi).norm(), 1e-8 * std::max(1.0, xi.norm())) << scale << " " << xi.transpose();
    }
  }
  // Exp agrees with the matrix exponential series of the 4x4 generator.
  const Vector7d xi = RandomSim3Twist(rng, 0.4);
  Eigen::Matrix4d G = Eigen::Matrix4d::Zero();
  G.topLeftCorner<3, 3>() = Hat(xi.segment<3>(3)) + xi(6) * Eigen::Matrix3d::Identity();
  G.topRightCorner<3, 1>() = xi.head<3>();
  Eigen::Matrix4d E = Eigen::Matrix4d::Identity(), term = Eigen::Matrix4d::Identity();
  for (int i = 1; i < 30; ++i) {
    term = term * G / i;
    E += term;
  }
  EXPECT_LT((Sim3::Exp(xi).Matrix() - E).norm(), 1e-12);
  const Sim3 a = Sim3::Exp(RandomSim3Twist(rng, 0.5)), b = Sim3::Exp(RandomSim3Twist(rng, 0.5));
  EXPECT_LT(((a * b).Matrix() - a.Matrix() * b.Matrix()).norm(), 1e-12);
  EXPECT_LT((a.Inverse().Matrix() - a.Matrix().inverse()).norm(), 1e-12);
}

TEST(Geometry, AdjointMatchesConjugation) {
  std::mt19937 rng(7);
  const SE3 T = SE3::Exp(RandomTwist(rng, 0.7));
  const Vector6d xi = RandomTwist(rng, 0.2);
  EXPECT_LT(((T * SE3::Exp(xi) * T.Inverse()).Log() - T.Adjoint() * xi).norm(), 1e-10);
  const Sim3 S = Sim3::Exp(RandomSim3Twist(rng, 0.7));
  const Vector7d z = RandomSim3Twist(rng, 0.2);
  EXPECT_LT(((S * Sim3::Exp(z) * S.Inverse()).Log() - S.Adjoint() * z).norm(), 1e-10);
}

// d/d(delta) of Exp(delta) * T * p at delta = 0 is [I, -[q]x, q] (q = T p): the Jacobian the
// trackers use. Checked against central differences.
TEST(Geometry, LeftPerturbationDerivatives) {
  std::mt19937 rng(11);
  const Sim3 T = Sim3::Exp(RandomSim3Twist(rng, 0.5));
  const Eigen::Vector3d p(0.2, -0.4, 1.3);
  const Eigen::Vector3d q = T * p;
  Eigen::Matrix<double, 3, 7> analytic;
  analytic.leftCols<3>().setIdentity();
  analytic.block<3, 3>(0, 3) = -Hat(q);
  analytic.col(6) = q;
  const double h = 1e-6;
  for (int i = 0; i < 7; ++i) {
    Vector7d d = Vector7d::Zero();
    d(i) = h;
    const Eigen::Vector3d num = ((Sim3::Exp(d) * T) * p - (Sim3::Exp(-d) * T) * p) / (2 * h);
    EXPECT_LT((num - analytic.col(i)).norm(), 1e-7) << i;
  }
  // SE(3) left Jacobian: Exp(xi + d) ~ Exp(J d) Exp(xi).
  const Vector6d xi = RandomTwist(rng, 0.5);
  for (int i = 3; i < 6; ++i) {
    Vector6d d = Vector6d::Zero();
    d(i) = h;
    const Eigen::Vector3d num = (LogSO3(ExpSO3(xi.tail<3>() + d.tail<3>()) * ExpSO3(xi.tail<3>()).conjugate()) -
                                 LogSO3(ExpSO3(xi.tail<3>() - d.tail<3>()) * ExpSO3(xi.tail<3>()).conjugate())) /
                                (2 * h);
    EXPECT_LT((num - LeftJacobianSO3(xi.tail<3>()).col(i - 3)).norm(), 1e-6);
  }
}

TEST(Geometry, Interpolation) {
  std::mt19937 rng(13);
  const SE3 a = SE3::Exp(RandomTwist(rng, 0.5)), b = SE3::Exp(RandomTwist(rng, 0.5));
  EXPECT_LT((Interpolate(a, b, 0.0).Matrix() - a.Matrix()).norm(), 1e-12);
  EXPECT_LT((Interpolate(a, b, 1.0).Matrix() - b.Matrix()).norm(), 1e-10);
  // Midpoint is equidistant on the geodesic.
  const SE3 m = Interpolate(a, b, 0.5);
  EXPECT_NEAR((a.Inverse() * m).Log().norm(), (m.Inverse() * b).Log().norm(), 1e-9);
  const Sim3 sa = Sim3::Exp(RandomSim3Twist(rng, 0.5)), sb = Sim3::Exp(RandomSim3Twist(rng, 0.5));
  const Sim3 sm = Interpolate(sa, sb, 0.5);
  EXPECT_NEAR(sm.scale(), std::sqrt(sa.scale() * sb.scale()), 1e-9);
}

TEST(Geometry, CameraLevels) {
  const PinholeCamera cam{640, 480, 500, 510, 319.5, 239.5};
  EXPECT_NO_THROW(cam.Validate(5));
  const PinholeCamera l2 = cam.Level(2);
  EXPECT_EQ(l2.width, 160);
  EXPECT_DOUBLE_EQ(l2.fx, 125);
  EXPECT_DOUBLE_EQ(l2.cx, (319.5 + 0.5) / 4 - 0.5);
  // A 3D point projects to corresponding pixel centres on both levels.
  const Eigen::Vector3d p(0.1, -0.05, 1.2);
  const Eigen::Vector2d u0 = cam.Project(p), u2 = l2.Project(p);
  EXPECT_NEAR((u0.x() + 0.5) / 4 - 0.5, u2.x(), 1e-12);
  EXPECT_THROW((PinholeCamera{630, 480, 500, 500, 1, 1}.Validate(5)), InvalidArgument);
}

TEST(Options, ValidateSaveLoadRoundTrip) {
  Options o;
  EXPECT_NO_THROW(o.Validate());
  o.kf_dist_weight = 3;
  o.max_iterations = {1, 2, 3, 4, 5};
  o.threaded = false;
  o.pose_graph_scale_fixed = true;
  const auto dir = test::TempDir("lsdslam_options");
  SaveOptions(dir / "opts.yaml", o);
  const Options r = LoadOptions(dir / "opts.yaml");
  EXPECT_EQ(r.kf_dist_weight, 3.f);
  EXPECT_EQ(r.max_iterations[3], 4);
  EXPECT_FALSE(r.threaded);
  EXPECT_TRUE(r.pose_graph_scale_fixed);
  EXPECT_EQ(r.min_use_grad, o.min_use_grad);
  Options bad;
  bad.tracking_finest_level = 4;
  bad.tracking_coarsest_level = 2;
  EXPECT_THROW(bad.Validate(), InvalidArgument);
  {
    std::ofstream f(dir / "typo.yaml");
    f << "%YAML:1.0\n---\nkf_dist_wieght: 3\n";
  }
  EXPECT_THROW(LoadOptions(dir / "typo.yaml"), FormatError);
  {
    std::ofstream f(dir / "invalid.yaml");
    f << "%YAML:1.0\n---\nmax_var: -1\n";
  }
  EXPECT_THROW(LoadOptions(dir / "invalid.yaml"), InvalidArgument);
  EXPECT_THROW(LoadOptions(dir / "missing.yaml"), IoError);
}

TEST(PointCloud, PlyRoundTripAndLayout) {
  PointCloud c{{1.f, 2.f, 3.f, 100.f}, {-1.f, 0.5f, 2.f, 7.f}};
  const auto dir = test::TempDir("lsdslam_ply");
  WritePly(dir / "c.ply", c);
  const PointCloud r = ReadPly(dir / "c.ply");
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[1].y, 0.5f);
  EXPECT_EQ(r[0].intensity, 100.f);
  std::ifstream f(dir / "c.ply", std::ios::binary);
  std::string s((std::istreambuf_iterator<char>(f)), {});
  EXPECT_NE(s.find("format binary_little_endian 1.0"), std::string::npos);
  EXPECT_NE(s.find("element vertex 2"), std::string::npos);
  EXPECT_EQ(s.size() - (s.find("end_header\n") + 11), 2 * 16u);
}

}  // namespace
}  // namespace serdp::lsdslam
