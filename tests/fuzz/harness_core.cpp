// Harnesses of the small text formats: calibration YAML, EuRoC csv, trajectories.
#include <string>

#include "core/calibration_io.h"
#include "core/camera.h"
#include "core/error.h"
#include "core/euroc.h"
#include "core/sonar_geometry.h"
#include "core/trajectory.h"
#include "eval/pose_track.h"
#include "harness.h"
#include "scratch_file.h"

namespace serdp::fuzz {

namespace {

// Runs f; a serdp::Error is the reader's answer to bad input, anything else escapes.
template <typename F>
void Try(F&& f) {
  try {
    f();
  } catch (const serdp::Error&) {
  }
}

}  // namespace

int FuzzCalibration(const uint8_t* data, size_t size) {
  const auto yaml = ScratchFile(data, size, "calib.yaml");
  Try([&] { (void)ReadStereoCalibration(yaml); });
  Try([&] { (void)ReadRosCameraInfo(yaml); });
  Try([&] { (void)ReadRosStereoPair(yaml, yaml); });
  Try([&] { (void)ReadEurocStereoCalibration(yaml, yaml); });
  Try([&] { (void)ReadSonarExtrinsic(yaml); });
  Try([&] { (void)ReadTargetDescription(yaml); });
  Try([&] { (void)ParseStereoCalibration(std::string(reinterpret_cast<const char*>(data), size), "fuzz"); });
  return 0;
}

int FuzzEurocCsv(const uint8_t* data, size_t size) {
  const auto csv = ScratchFile(data, size, "data.csv");
  Try([&] { (void)euroc::ReadImageCsv(csv); });
  Try([&] { (void)euroc::ReadPingIndex(csv); });
  return 0;
}

int FuzzTrajectory(const uint8_t* data, size_t size) {
  const auto traj = ScratchFile(data, size, "traj.txt");
  Try([&] { (void)ReadTumTrajectory(traj); });
  Try([&] { (void)eval::ReadEurocTrajectory(traj); });
  Try([&] { (void)eval::ReadKittiTrajectory(traj); });
  Try([&] { (void)eval::ReadKittiTrajectory(traj, traj); });  // the same bytes as its times file
  Try([&] { (void)eval::ReadPoseTrack(traj); });
  return 0;
}

}  // namespace serdp::fuzz
