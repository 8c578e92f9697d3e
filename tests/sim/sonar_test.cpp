// Sonar rendering against known geometry: reflectors land in the right (range, beam) cell,
// the elevation aperture gates returns, the bearing table spans the aperture, and pings are
// valid Oculus messages.
#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>

#include "core/sonar_geometry.h"
#include "oculus/client.h"
#include "oculus/ping.h"
#include "oculus/simulator.h"
#include "sim/sensor_head.h"
#include "sim/sonar_renderer.h"

namespace serdp::sim {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

SonarOptions Quiet(SonarMode mode = SonarMode::kHighFrequency, int beams = 512) {
  SonarOptions o;
  o.mode = mode;
  o.beams = beams;
  o.max_range = 2.0;
  o.speckle_looks = 0;
  o.noise_floor = 0;
  return o;
}

// Open water with one steel sphere at (range, bearing, elevation) from a sonar at the origin.
SceneSpec SphereAt(double range, double bearing_deg, double elevation_deg, double radius) {
  SceneSpec s;
  s.with_tank = false;
  ObjectSpec o;
  o.type = ObjectType::kSphere;
  o.radius = radius;
  o.pose.translation() = SonarPolarToCartesian({range, bearing_deg * kDeg, elevation_deg * kDeg});
  s.objects.push_back(o);
  return s;
}

struct Peak {
  int bin = -1, beam = -1;
  int value = 0;
};

Peak FindPeak(const cv::Mat& img) {
  Peak p;
  for (int r = 0; r < img.rows; ++r)
    for (int b = 0; b < img.cols; ++b)
      if (img.at<uint8_t>(r, b) > p.value) p = {r, b, img.at<uint8_t>(r, b)};
  return p;
}

// Peak of the linear (unsaturated, noise-free) image.
Peak FindLinearPeak(const cv::Mat& lin) {
  Peak p;
  double best = 0;
  for (int r = 0; r < lin.rows; ++r)
    for (int b = 0; b < lin.cols; ++b)
      if (lin.at<float>(r, b) > best) {
        best = lin.at<float>(r, b);
        p = {r, b, 1};
      }
  return p;
}

int NearestBeam(const std::vector<double>& bearings, double theta) {
  int best = 0;
  for (size_t i = 0; i < bearings.size(); ++i)
    if (std::abs(bearings[i] - theta) < std::abs(bearings[best] - theta)) best = static_cast<int>(i);
  return best;
}

TEST(SimSonar, BearingTableSpansApertureNonUniformly) {
  for (auto [mode, half] : {std::pair{SonarMode::kHighFrequency, 3000}, std::pair{SonarMode::kLowFrequency, 6500}}) {
    for (int beams : {256, 512}) {
      const auto t = Quiet(mode, beams).BearingsCentiDeg();
      ASSERT_EQ(static_cast<int>(t.size()), beams);
      EXPECT_EQ(t.front(), -half);
      EXPECT_EQ(t.back(), half);
      for (int i = 1; i < beams; ++i) ASSERT_GT(t[i], t[i - 1]);
      EXPECT_EQ(t[beams / 2 - 1], -t[beams / 2]);  // symmetric
      const int centre_step = t[beams / 2] - t[beams / 2 - 1];
      const int edge_step = t[beams - 1] - t[beams - 2];
      EXPECT_GT(edge_step, centre_step);  // wider steps towards the edges
      if (mode == SonarMode::kHighFrequency && beams == 256) {
        // As the real 2.1 MHz table: steps 22..26 (0.01 deg), centre pair +-11.
        EXPECT_EQ(t[128], 11);
        for (int i = 1; i < beams; ++i) {
          EXPECT_GE(t[i] - t[i - 1], 22);
          EXPECT_LE(t[i] - t[i - 1], 26);
        }
      }
    }
  }
}

TEST(SimSonar, BearingTableMatchesTheOculusSimulator) {
  for (int beams : {256, 512}) {
    EXPECT_EQ(Quiet(SonarMode::kHighFrequency, beams).BearingsCentiDeg(),
              oculus::DefaultBearings(oculus::FreqMode::kHighFrequency, beams));
    EXPECT_EQ(Quiet(SonarMode::kLowFrequency, beams).BearingsCentiDeg(),
              oculus::DefaultBearings(oculus::FreqMode::kLowFrequency, beams));
  }
}

TEST(SimSonar, SphereReflectorLandsInItsRangeBinAndBeam) {
  for (auto [range, bearing] : {std::pair{1.0, 10.0}, std::pair{0.7, -22.0}, std::pair{1.6, 0.3}}) {
    const double radius = 0.015;
    Scene scene(SphereAt(range, bearing, 1.0, radius));
    SonarRenderer r(scene, Quiet());
    const SonarFrame f = r.Render(Eigen::Isometry3d::Identity(), 1, 0);
    ASSERT_GT(FindPeak(f.intensity).value, 40) << "reflector not visible";
    const Peak p = FindLinearPeak(r.RenderLinear(Eigen::Isometry3d::Identity()));
    const int expect_bin = static_cast<int>((range - radius) / f.range_resolution);
    const int expect_beam = NearestBeam(f.bearings, bearing * kDeg);
    EXPECT_NEAR(p.bin, expect_bin, 2) << "range " << range;
    EXPECT_NEAR(p.beam, expect_beam, 2) << "bearing " << bearing;
    // Nothing bright away from the reflector.
    int far_max = 0;
    for (int rr = 0; rr < f.intensity.rows; ++rr)
      for (int b = 0; b < f.intensity.cols; ++b)
        if (std::abs(rr - expect_bin) > 12 || std::abs(b - expect_beam) > 20)
          far_max = std::max<int>(far_max, f.intensity.at<uint8_t>(rr, b));
    EXPECT_EQ(far_max, 0);
  }
}

TEST(SimSonar, PointReflectorLandsInExactBin) {
  SceneSpec s;
  s.with_tank = false;
  ObjectSpec o;
  o.type = ObjectType::kPointReflector;
  o.acoustic = 2.0;
  const double range = 1.2345, bearing = -17.3 * kDeg;
  o.pose.translation() = SonarPolarToCartesian({range, bearing, 2 * kDeg});
  s.objects.push_back(o);
  Scene scene(s);
  SonarRenderer r(scene, Quiet(SonarMode::kHighFrequency, 256));
  const SonarFrame f = r.Render(Eigen::Isometry3d::Identity(), 1, 0);
  EXPECT_GT(FindPeak(f.intensity).value, 200);
  const Peak p = FindLinearPeak(r.RenderLinear(Eigen::Isometry3d::Identity()));
  EXPECT_EQ(p.bin, static_cast<int>(range / f.range_resolution));
  EXPECT_NEAR(p.beam, NearestBeam(f.bearings, bearing), 1);
}

TEST(SimSonar, OutsideElevationApertureIsNotSeen) {
  const double radius = 0.015;
  // 2.1 MHz: 12 deg aperture (+-6). Inside at 4 deg, outside at 9 deg.
  {
    Scene in(SphereAt(1.0, 5, 4.0, radius)), out(SphereAt(1.0, 5, 9.0, radius));
    SonarRenderer ri(in, Quiet()), ro(out, Quiet());
    EXPECT_GT(FindPeak(ri.Render(Eigen::Isometry3d::Identity(), 1, 0).intensity).value, 30);
    EXPECT_EQ(FindPeak(ro.Render(Eigen::Isometry3d::Identity(), 1, 0).intensity).value, 0);
    // The same for a point reflector just outside.
    SceneSpec s;
    s.with_tank = false;
    ObjectSpec o;
    o.type = ObjectType::kPointReflector;
    o.acoustic = 5.0;
    o.pose.translation() = SonarPolarToCartesian({1.0, 0.0, 6.5 * kDeg});
    s.objects.push_back(o);
    Scene ps(s);
    EXPECT_EQ(FindPeak(SonarRenderer(ps, Quiet()).Render(Eigen::Isometry3d::Identity(), 1, 0).intensity).value, 0);
  }
  // 1.2 MHz: 20 deg aperture, so 9 deg is inside.
  {
    Scene out(SphereAt(1.0, 5, 9.0, radius));
    SonarRenderer r(out, Quiet(SonarMode::kLowFrequency, 256));
    EXPECT_GT(FindPeak(r.Render(Eigen::Isometry3d::Identity(), 1, 0).intensity).value, 20);
  }
}

TEST(SimSonar, PingsAreValidOculusMessages) {
  Scene scene(SphereAt(1.0, 10, 0, 0.02));
  SonarOptions o = Quiet();
  o.speed_of_sound = 1487.5;
  SonarRenderer r(scene, o);
  SonarFrame f = r.Render(Eigen::Isometry3d::Identity(), 1, 42);
  const oculus::FireConfig cfg = FireConfigFor(o);
  const oculus::Bytes msg = ToOculusMessage(f, cfg);
  EXPECT_EQ(oculus::ValidatePing(msg), "");
  const oculus::PingView v(oculus::MakeShared(msg));
  EXPECT_EQ(v.n_beams(), 512);
  EXPECT_EQ(v.n_ranges(), f.intensity.rows);
  EXPECT_EQ(v.ping_id(), 42u);
  EXPECT_DOUBLE_EQ(v.range_resolution(), f.range_resolution);
  EXPECT_DOUBLE_EQ(v.speed_of_sound(), 1487.5);
  EXPECT_NEAR(v.frequency(), 2.1e6, 1);
  EXPECT_EQ(v.fire().master_mode, 2);
  EXPECT_EQ(v.bearings_raw(), o.BearingsCentiDeg());
  EXPECT_NEAR(v.max_range(), 2.0, 2 * f.range_resolution);
  const Peak p = FindPeak(f.intensity);
  ASSERT_GT(p.value, 0);
  EXPECT_EQ(v.sample(p.bin, p.beam), static_cast<uint32_t>(p.value));
  uint64_t sum = 0;
  for (int rr = 0; rr < f.intensity.rows; ++rr)
    for (int b = 0; b < f.intensity.cols; ++b) sum += f.intensity.at<uint8_t>(rr, b);
  EXPECT_EQ(v.image_sum(), sum);
}

TEST(SimSonar, PingSourceFollowsTheFiredConfiguration) {
  SensorHeadOptions ho;
  ho.scene.tank.texture_resolution = 0.004;
  ManualClock clock(Timestamp(0));
  SensorHead head(ho, clock, Timestamp(0));
  auto source = head.MakePingSource();
  oculus::FireConfig cfg;
  cfg.range_m = 3.0;
  cfg.freq = oculus::FreqMode::kLowFrequency;
  cfg.n_beams = 256;
  cfg.speed_of_sound = 1480;
  const oculus::SonarImage img = source->Render(cfg, 256, Timestamp(500'000'000));
  EXPECT_EQ(img.n_beams, 256);
  EXPECT_EQ(static_cast<int>(img.bearings.size()), 256);
  EXPECT_EQ(img.BearingsCentiDeg().front(), -6500);
  EXPECT_EQ(img.BearingsCentiDeg().back(), 6500);
  EXPECT_NEAR(img.n_ranges * img.range_resolution, 3.0, 0.01);
  EXPECT_DOUBLE_EQ(img.speed_of_sound, 1480);
  EXPECT_NEAR(img.frequency, 1.2e6, 1);
  ASSERT_EQ(img.intensity.size(), static_cast<size_t>(img.n_ranges) * img.n_beams);
  // The tank floor and objects return energy; values are normalized.
  float mx = 0;
  for (float v : img.intensity) {
    ASSERT_GE(v, 0.0f);
    ASSERT_LE(v, 1.0f);
    mx = std::max(mx, v);
  }
  EXPECT_GT(mx, 0.3f);
}

TEST(SimSonar, ServesPingsThroughTheOculusSimulatorOverLoopback) {
  SensorHeadOptions ho;
  ho.scene.tank.texture_resolution = 0.004;
  SensorHead head(ho);  // live: steady clock, motion time 0 = now
  oculus::SimulatorOptions so;
  so.data_port = 0;
  so.status_port = static_cast<uint16_t>(40000 + getpid() % 20000);  // nobody listens; unicast to loopback
  so.broadcast = false;
  so.source = head.MakePingSource();
  oculus::SimulatorServer server(so);
  server.Start();
  std::mutex m;
  std::condition_variable cv;
  std::vector<oculus::Ping> got;
  oculus::ClientOptions co;
  co.address = "127.0.0.1";
  co.data_port = server.data_port();
  co.status_port = 0;
  co.config.range_m = 1.5;
  co.config.n_beams = 256;
  co.config.ping_rate = oculus::PingRate::kHighest;
  oculus::ClientCallbacks cb;
  cb.on_ping = [&](const oculus::Ping& p) {
    std::lock_guard lock(m);
    got.push_back(p);
    cv.notify_all();
  };
  oculus::Client client(co, cb);
  client.Start();
  {
    std::unique_lock lock(m);
    ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(20), [&] { return got.size() >= 2; }));
  }
  client.Stop();
  server.Stop();
  const oculus::PingView v = got[1].View();
  EXPECT_EQ(v.n_beams(), 256);
  EXPECT_EQ(v.bearings_raw(), Quiet(SonarMode::kHighFrequency, 256).BearingsCentiDeg());
  EXPECT_NEAR(v.max_range(), 1.5, 0.01);
  EXPECT_NEAR(v.frequency(), 2.1e6, 1);
  EXPECT_GT(v.image_sum(), 0u);  // the tank returns energy
  EXPECT_GT(v.ping_id(), got[0].View().ping_id());
}

}  // namespace
}  // namespace serdp::sim
