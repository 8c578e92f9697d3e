// The gantry limits shared by serdp_sim's orbit and the recorder's simulated head.
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "sim/motion.h"

namespace serdp::sim {
namespace {

double ArmYawDeg(const GantryMotion& m, double t) {
  const Eigen::Vector2d arm = m.WorldFromHead(t).translation().head<2>() - m.options().pivot;
  return std::atan2(arm.y(), arm.x()) * 180 / M_PI;
}

TEST(Gantry, OrbitSweepsAtMost120DegreesAtUpTo15DegreesPerSecond) {
  const GantryOptions base;
  const GantryOptions shortrun = OrbitGantry(4);
  EXPECT_EQ(shortrun.duration, 4);
  EXPECT_DOUBLE_EQ(shortrun.arm_yaw_end_deg - shortrun.arm_yaw_start_deg, 60);  // 15 deg/s * 4 s
  EXPECT_DOUBLE_EQ(shortrun.head_yaw_sweep_deg, base.head_yaw_sweep_deg * 0.4);
  const GantryOptions longrun = OrbitGantry(30);
  EXPECT_DOUBLE_EQ(longrun.arm_yaw_end_deg - longrun.arm_yaw_start_deg, kMaxArmSweepDeg);
  EXPECT_DOUBLE_EQ(longrun.head_yaw_sweep_deg, base.head_yaw_sweep_deg);
  const GantryOptions survey = OrbitGantry(30, 360);
  EXPECT_DOUBLE_EQ(survey.arm_yaw_end_deg - survey.arm_yaw_start_deg, 360);
  // The default gantry is the 10 s orbit.
  const GantryOptions ten = OrbitGantry(10);
  EXPECT_DOUBLE_EQ(ten.arm_yaw_end_deg, base.arm_yaw_end_deg);
  EXPECT_DOUBLE_EQ(ten.head_yaw_sweep_deg, base.head_yaw_sweep_deg);
  // The pose follows: radius 0.75 m about the pivot, 60 deg of arm travel over the 4 s run.
  const GantryMotion m(shortrun);
  EXPECT_NEAR((m.WorldFromHead(2).translation().head<2>() - base.pivot).norm(), base.arm_radius, 1e-9);
  EXPECT_NEAR(ArmYawDeg(m, 4) - ArmYawDeg(m, 0), 60, 1e-6);
  EXPECT_THROW(OrbitGantry(0), InvalidArgument);
}

TEST(Gantry, StaticHoldsTheOrbitsStartPose) {
  const GantryMotion still(StaticGantry(5));
  const GantryMotion orbit(OrbitGantry(5));
  EXPECT_TRUE(still.WorldFromHead(0).isApprox(orbit.WorldFromHead(0), 1e-12));
  EXPECT_TRUE(still.WorldFromHead(3).isApprox(still.WorldFromHead(0), 1e-12));
  EXPECT_FALSE(orbit.WorldFromHead(3).isApprox(orbit.WorldFromHead(0), 1e-6));
}

}  // namespace
}  // namespace serdp::sim
