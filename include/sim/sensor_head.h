#pragma once
// A simulated sensor head: stereo cameras and the imaging sonar on the gantry (or a TUM
// trajectory) in the test tank, with exact ground truth. Frames and pings can be pulled in
// time order (Next), rendered at arbitrary times, or served to the Oculus simulator through
// MakePingSource() (cameras in process, sonar over TCP like the real head).
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <variant>

#include "core/camera.h"
#include "core/sonar_geometry.h"
#include "core/time.h"
#include "core/trajectory.h"
#include "oculus/messages.h"
#include "oculus/ping.h"
#include "oculus/simulator.h"
#include "sim/camera_renderer.h"
#include "sim/motion.h"
#include "sim/scene.h"
#include "sim/sonar_renderer.h"

namespace serdp::sim {

// The report's head: sonar centred under the cameras, 10 cm below and 3 cm behind the left
// camera's optical centre plane, rotation near identity (0.8 deg pitch up, 0.5 deg yaw).
SonarExtrinsic DefaultSonarExtrinsic(double baseline = 0.15);

struct SensorHeadOptions {
  SceneSpec scene = DefaultTankScene();
  GantryOptions gantry;   // used when trajectory is empty
  Trajectory trajectory;  // world_from_left_camera; non-empty = replaces the gantry
  StereoRigOptions cameras;
  SonarOptions sonar;
  SonarExtrinsic extrinsic = DefaultSonarExtrinsic();
  double sonar_rate = 10;  // pings per second for Next() (0 = no pings)
  uint64_t seed = 1;       // noise seed; same seed, same bytes
  bool parallel = true;    // TBB rendering (false: calling thread only)
  bool realtime = false;   // Next() waits until the clock reaches the sample time
  void Validate() const;
};

// What a built-in scene name sets besides the scene (serdp_sim --scene NAME, before the other
// flags): "cad" is seen from a close gantry (arm 0.3 m, head 0.25 m up: its objects 0.3-0.5 m
// away) at exposure 0.2, so the head lights at that range do not saturate. Other names: nothing.
void ApplyScenePreset(const std::string& scene_name, SensorHeadOptions* head);

// Fire configuration equivalent to the sonar options (8-bit, v2, metres, simple return).
oculus::FireConfig FireConfigFor(const SonarOptions& sonar);
// SonarOptions for a client's fire configuration (mode, beams, range, gain, gamma, speed of
// sound), keeping the rendering settings of `base`.
SonarOptions SonarOptionsFor(const oculus::FireConfig& cfg, const SonarOptions& base);
// Serializes a rendered ping as an Oculus simple ping result through the oculus library.
oculus::Bytes ToOculusMessage(const SonarFrame& frame, const oculus::FireConfig& cfg);

using SensorSample = std::variant<StereoFrame, SonarFrame>;

class SensorHead {
 public:
  // Motion time 0 is `start` on `clock` (default: clock.Now() at construction). The clock
  // must outlive the head.
  explicit SensorHead(SensorHeadOptions options, const Clock& clock = SteadyClock::Instance(),
                      std::optional<Timestamp> start = std::nullopt);
  ~SensorHead();
  SensorHead(const SensorHead&) = delete;
  SensorHead& operator=(const SensorHead&) = delete;

  // The next stereo frame (frame k at start + k / fps). With realtime, waits for its time.
  StereoFrame NextStereoFrame();
  // The next frame or ping, whichever is earlier (frames first on ties).
  SensorSample Next();
  // Stereo frame k, without advancing.
  StereoFrame RenderStereo(int64_t index) const;
  // A ping at time t (pose interpolated at t); ping ids count up from 0 across calls.
  SonarFrame RenderPing(Timestamp t);
  // The same as an Oculus message (8-bit v2 unless cfg says otherwise).
  oculus::Bytes RenderPingMessage(Timestamp t, const oculus::FireConfig& cfg);
  // A PingSource for oculus::SimulatorServer; keeps the head's state alive by itself.
  std::shared_ptr<oculus::PingSource> MakePingSource();

  Timestamp start() const;
  Timestamp FrameTime(int64_t index) const;
  Timestamp PingTime(int64_t index) const;
  double MotionTime(Timestamp t) const;  // seconds since start
  Eigen::Isometry3d WorldFromLeft(Timestamp t) const;
  Eigen::Isometry3d WorldFromSonar(Timestamp t) const;
  const StereoCalibration& calibration() const;
  const SonarExtrinsic& extrinsic() const;
  const SensorHeadOptions& options() const;
  const Scene& scene() const;
  const Motion& motion() const;

  struct State;  // implementation detail (shared with the ping source)

 private:
  std::shared_ptr<State> state_;
};

}  // namespace serdp::sim
