#include "ros/convert.h"

#include <Eigen/Geometry>

#include <cmath>
#include <numbers>

#include "core/error.h"
#include "core/error_kinds.h"
#include "oculus/sonar_image.h"

namespace serdp::ros {

Vector3 BeamDirection(double bearing_rad) { return {std::cos(bearing_rad), std::sin(bearing_rad), 0.0}; }
double BearingOf(const Vector3& d) { return std::atan2(d.y, d.x); }

ProjectedSonarImage ToProjectedSonarImage(const oculus::PingView& ping, const Header& header) {
  ProjectedSonarImage m;
  m.header = header;
  m.ping_info.frequency = static_cast<float>(ping.frequency());
  m.ping_info.sound_speed = static_cast<float>(ping.speed_of_sound());
  const auto& ap = oculus::ApertureOfFrequency(ping.frequency());
  const int nb = ping.n_beams(), nr = ping.n_ranges();
  m.ping_info.rx_beamwidths.assign(static_cast<size_t>(nb),
                                   static_cast<float>(ap.beam_width_deg * std::numbers::pi / 180));
  m.ping_info.tx_beamwidths.assign(static_cast<size_t>(nb), static_cast<float>(ap.ElevationRad()));
  m.beam_directions.reserve(static_cast<size_t>(nb));
  for (int b = 0; b < nb; ++b) m.beam_directions.push_back(BeamDirection(ping.bearing_rad(b)));
  m.ranges.reserve(static_cast<size_t>(nr));
  for (int r = 0; r < nr; ++r) m.ranges.push_back(static_cast<float>((r + 0.5) * ping.range_resolution()));
  const int s = ping.bytes_per_sample();
  m.image.dtype = s == 1 ? SonarImageData::kUint8 : s == 2 ? SonarImageData::kUint16 : SonarImageData::kUint32;
  if (s == 3)
    throw InvalidData("ping " + std::to_string(ping.ping_id()) + ": 24-bit samples have no ProjectedSonarImage dtype");
  m.image.beam_count = static_cast<uint32_t>(nb);
  m.image.data.reserve(static_cast<size_t>(nb) * nr * s);
  for (int r = 0; r < nr; ++r) {
    auto row = ping.row(r);  // little-endian samples, as the message wants (is_bigendian false)
    m.image.data.insert(m.image.data.end(), row.begin(), row.end());
  }
  return m;
}

oculus::Bytes ToOculusPing(const ProjectedSonarImage& m, uint32_t ping_id) {
  const size_t nb = m.beam_directions.size(), nr = m.ranges.size();
  if (nb == 0 || nr == 0) throw InvalidData("ProjectedSonarImage without beams or ranges");
  if (nb > 65535 || nr > 65535) throw InvalidData("ProjectedSonarImage larger than an Oculus ping holds");
  if (m.image.beam_count != nb) throw InvalidData("ProjectedSonarImage: image.beam_count differs from the beam count");
  int bytes = 0;
  if (m.image.dtype == SonarImageData::kUint8) bytes = 1;
  if (m.image.dtype == SonarImageData::kUint16) bytes = 2;
  if (m.image.dtype == SonarImageData::kUint32) bytes = 4;
  if (bytes == 0)
    throw InvalidData("ProjectedSonarImage: dtype " + std::to_string(m.image.dtype) + " is not uint8/16/32");
  if (m.image.data.size() != nb * nr * static_cast<size_t>(bytes))
    throw InvalidData("ProjectedSonarImage: " + std::to_string(m.image.data.size()) + " data bytes for " +
                      std::to_string(nb) + " beams x " + std::to_string(nr) + " ranges");
  for (const auto& d : m.beam_directions)
    if (std::abs(d.z) > 1e-6) throw InvalidData("ProjectedSonarImage with elevated beams: not a 1-D imaging sonar");
  const double res = nr > 1 ? (m.ranges.back() - m.ranges.front()) / static_cast<double>(nr - 1) : 2.0 * m.ranges[0];
  for (size_t i = 0; i < nr; ++i)
    if (std::abs(m.ranges[i] - (m.ranges[0] + static_cast<double>(i) * res)) > 1e-3 * std::max(res, 1e-3))
      throw InvalidData("ProjectedSonarImage: range bins are not evenly spaced");
  oculus::FireConfig fc;
  fc.data_bits = 8 * bytes;
  fc.n_beams = nb == 512 ? 512 : 256;
  fc.freq = m.ping_info.frequency > 0 && m.ping_info.frequency < 1.6e6 ? oculus::FreqMode::kLowFrequency
                                                                       : oculus::FreqMode::kHighFrequency;
  fc.speed_of_sound = m.ping_info.sound_speed;
  fc.range_m = std::clamp(static_cast<double>(nr) * res, 0.1, 120.0);
  oculus::PingContent c;
  c.n_beams = static_cast<int>(nb);
  c.n_ranges = static_cast<int>(nr);
  for (const auto& d : m.beam_directions)
    c.bearings.push_back(static_cast<int16_t>(std::lround(BearingOf(d) * 180.0 / std::numbers::pi * 100.0)));
  c.samples.resize(nb * nr);
  const bool be = m.image.is_bigendian;
  for (size_t i = 0; i < nb * nr; ++i) {
    uint32_t v = 0;
    for (int k = 0; k < bytes; ++k) {
      const uint8_t byte = m.image.data[i * static_cast<size_t>(bytes) + static_cast<size_t>(k)];
      v |= static_cast<uint32_t>(byte) << (8 * (be ? bytes - 1 - k : k));
    }
    c.samples[i] = v;
  }
  c.range_resolution = res;
  c.frequency = m.ping_info.frequency;
  c.speed_of_sound_used = m.ping_info.sound_speed;
  c.ping_id = ping_id;
  return oculus::BuildPing(fc, c);
}

CameraInfo ToCameraInfo(const CameraIntrinsics& cam, const Header& header, const Eigen::Matrix3d& rect,
                        const Eigen::Matrix<double, 3, 4>* projection) {
  CameraInfo m;
  m.header = header;
  m.width = static_cast<uint32_t>(cam.width);
  m.height = static_cast<uint32_t>(cam.height);
  m.distortion_model = "plumb_bob";
  m.d.assign(cam.dist.begin(), cam.dist.end());
  const Eigen::Matrix3d K = cam.K();
  Eigen::Matrix<double, 3, 4> P = Eigen::Matrix<double, 3, 4>::Zero();
  P.leftCols<3>() = K;
  if (projection) P = *projection;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      m.k[static_cast<size_t>(3 * r + c)] = K(r, c);
      m.r[static_cast<size_t>(3 * r + c)] = rect(r, c);
    }
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) m.p[static_cast<size_t>(4 * r + c)] = P(r, c);
  return m;
}

CameraIntrinsics FromCameraInfo(const CameraInfo& m) {
  if (!m.d.empty() && m.distortion_model != "plumb_bob" && m.distortion_model != "rational_polynomial")
    throw InvalidData("CameraInfo distortion model '" + m.distortion_model + "' (plumb_bob expected)");
  CameraIntrinsics c;
  c.width = static_cast<int>(m.width);
  c.height = static_cast<int>(m.height);
  c.fx = m.k[0], c.cx = m.k[2], c.fy = m.k[4], c.cy = m.k[5];
  for (size_t i = 0; i < std::min<size_t>(5, m.d.size()); ++i) c.dist[i] = m.d[i];
  c.Validate();
  return c;
}

TransformStamped MakeTransform(const Header& header, const std::string& child, const Eigen::Matrix3d& R,
                               const Eigen::Vector3d& t) {
  TransformStamped tf;
  tf.header = header;
  tf.child_frame_id = child;
  tf.translation = {t.x(), t.y(), t.z()};
  const Eigen::Quaterniond q(R);
  tf.rotation = {q.x(), q.y(), q.z(), q.w()};
  return tf;
}

Eigen::Matrix3d SonarAxesToRos() {
  Eigen::Matrix3d M;
  M << 0, 0, 1, 1, 0, 0, 0, 1, 0;  // x_ros = z (forward), y_ros = x (starboard), z_ros = y (down)
  return M;
}

}  // namespace serdp::ros
