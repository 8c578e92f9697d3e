#pragma once
// serdp types <-> the ROS messages of ros/messages.h: an Oculus ping as a
// marine_acoustic_msgs/ProjectedSonarImage (and back to Oculus bytes), a camera as
// sensor_msgs/CameraInfo (plumb_bob), rigid transforms as TF. Frames: the cameras are ROS
// optical frames (z forward, x right, y down: serdp's camera axes); the sonar frame "sonar"
// is x forward (zero bearing), y starboard, z down (ProjectedSonarImage's convention),
// i.e. serdp's sonar axes (z fwd, x stbd, y down) permuted. See docs/ros.md.
#include <Eigen/Core>

#include "core/camera.h"
#include "core/sonar_geometry.h"
#include "oculus/ping.h"
#include "ros/messages.h"

namespace serdp::ros {

// Bearing theta (rad, + starboard) -> unit beam direction (cos theta, sin theta, 0).
Vector3 BeamDirection(double bearing_rad);
double BearingOf(const Vector3& direction);

// Beam directions from the bearing table, ranges = bin centres ((i + 0.5) * resolution),
// frequency and sound speed, rx/tx beam widths of the M1200d mode, samples in the ping's
// bit depth (uint8/16/32), range-major, without the per-row gain prefix.
ProjectedSonarImage ToProjectedSonarImage(const oculus::PingView& ping, const Header& header);
// An Oculus simple ping result (v2) carrying the message's beams, ranges and samples.
// Throws InvalidData for what Oculus pings cannot hold (not 1-D, uneven range bins, more
// than 65535 beams or ranges, float or signed samples).
oculus::Bytes ToOculusPing(const ProjectedSonarImage& image, uint32_t ping_id);

// plumb_bob CameraInfo: d = k1 k2 p1 p2 k3, k = K, r = rectification, p = projection
// (K | 0 when not given).
CameraInfo ToCameraInfo(const CameraIntrinsics& cam, const Header& header,
                        const Eigen::Matrix3d& rectification = Eigen::Matrix3d::Identity(),
                        const Eigen::Matrix<double, 3, 4>* projection = nullptr);
// Intrinsics of a plumb_bob (or distortion-free) CameraInfo; InvalidData otherwise.
CameraIntrinsics FromCameraInfo(const CameraInfo& info);

// TF of frame `child` in `parent`: p_parent = R * p_child + t.
TransformStamped MakeTransform(const Header& header, const std::string& child, const Eigen::Matrix3d& R,
                               const Eigen::Vector3d& t);
// serdp sonar axes -> the ROS sonar frame: x_ros = M * x_serdp.
Eigen::Matrix3d SonarAxesToRos();

}  // namespace serdp::ros
