#include "ros/messages.h"

#include <functional>
#include <map>
#include <set>

#include "core/error.h"
#include "ros/cdr.h"

namespace serdp::ros {
namespace {

// Definitions without comments, keyed by "pkg/Type"; field types of the same package are
// unqualified, as in the .msg files.
const std::map<std::string, std::string>& Definitions() {
  static const std::map<std::string, std::string> defs = {
      {"builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"},
      {"std_msgs/Header", "builtin_interfaces/Time stamp\nstring frame_id\n"},
      {"sensor_msgs/Image",
       "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\n"
       "uint8[] data\n"},
      {"sensor_msgs/CompressedImage", "std_msgs/Header header\nstring format\nuint8[] data\n"},
      {"sensor_msgs/RegionOfInterest",
       "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n"},
      {"sensor_msgs/CameraInfo",
       "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\nfloat64[9] k\n"
       "float64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\nRegionOfInterest roi\n"},
      {"sensor_msgs/PointField",
       "uint8 INT8=1\nuint8 UINT8=2\nuint8 INT16=3\nuint8 UINT16=4\nuint8 INT32=5\nuint8 UINT32=6\n"
       "uint8 FLOAT32=7\nuint8 FLOAT64=8\nstring name\nuint32 offset\nuint8 datatype\nuint32 count\n"},
      {"sensor_msgs/PointCloud2",
       "std_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\nbool is_bigendian\n"
       "uint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n"},
      {"geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"},
      {"geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"},
      {"geometry_msgs/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"},
      {"geometry_msgs/Transform", "Vector3 translation\nQuaternion rotation\n"},
      {"geometry_msgs/TransformStamped", "std_msgs/Header header\nstring child_frame_id\nTransform transform\n"},
      {"geometry_msgs/Pose", "Point position\nQuaternion orientation\n"},
      {"geometry_msgs/PoseStamped", "std_msgs/Header header\nPose pose\n"},
      {"tf2_msgs/TFMessage", "geometry_msgs/TransformStamped[] transforms\n"},
      {"nav_msgs/Path", "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n"},
      {"marine_acoustic_msgs/PingInfo",
       "float32 frequency\nfloat32 sound_speed\nfloat32[] tx_beamwidths\nfloat32[] rx_beamwidths\n"},
      {"marine_acoustic_msgs/SonarImageData",
       "uint32 DTYPE_UINT8=0\nuint32 DTYPE_INT8=1\nuint32 DTYPE_UINT16=2\nuint32 DTYPE_INT16=3\n"
       "uint32 DTYPE_UINT32=4\nuint32 DTYPE_INT32=5\nuint32 DTYPE_UINT64=6\nuint32 DTYPE_INT64=7\n"
       "uint32 DTYPE_FLOAT32=8\nuint32 DTYPE_FLOAT64=9\nbool is_bigendian\nuint32 dtype\nuint32 beam_count\n"
       "uint8[] data\n"},
      {"marine_acoustic_msgs/ProjectedSonarImage",
       "std_msgs/Header header\nPingInfo ping_info\ngeometry_msgs/Vector3[] beam_directions\nfloat32[] ranges\n"
       "SonarImageData image\n"},
      {"serdp_msgs/OculusPing", "std_msgs/Header header\nuint8[] data\n"},
  };
  return defs;
}

// The complex field types a definition uses, qualified ("pkg/Type").
std::vector<std::string> Dependencies(const std::string& type, const std::string& def) {
  static const std::set<std::string> primitive = {"bool",   "byte",    "char",    "int8",   "uint8",
                                                  "int16",  "uint16",  "int32",   "uint32", "int64",
                                                  "uint64", "float32", "float64", "string", "wstring"};
  const std::string pkg = type.substr(0, type.find('/'));
  std::vector<std::string> deps;
  size_t p = 0;
  while (p < def.size()) {
    size_t e = def.find('\n', p);
    const std::string line = def.substr(p, e - p);
    p = e == std::string::npos ? def.size() : e + 1;
    std::string t = line.substr(0, line.find(' '));
    if (auto b = t.find('['); b != std::string::npos) t = t.substr(0, b);
    if (t.empty() || primitive.count(t) || line.find('=') != std::string::npos) continue;
    deps.push_back(t.find('/') == std::string::npos ? pkg + "/" + t : t);
  }
  return deps;
}

void Put(CdrWriter& w, const Header& h) {
  w.Put<int32_t>(h.stamp.sec);
  w.Put<uint32_t>(h.stamp.nanosec);
  w.String(h.frame_id);
}
void Get(CdrReader& r, Header& h) {
  h.stamp.sec = r.Get<int32_t>();
  h.stamp.nanosec = r.Get<uint32_t>();
  h.frame_id = r.String();
}
void Put(CdrWriter& w, const Vector3& v) { w.Put(v.x), w.Put(v.y), w.Put(v.z); }
void Get(CdrReader& r, Vector3& v) { v.x = r.Get<double>(), v.y = r.Get<double>(), v.z = r.Get<double>(); }
void Put(CdrWriter& w, const Quaternion& q) { w.Put(q.x), w.Put(q.y), w.Put(q.z), w.Put(q.w); }
void Get(CdrReader& r, Quaternion& q) {
  q.x = r.Get<double>(), q.y = r.Get<double>(), q.z = r.Get<double>(), q.w = r.Get<double>();
}
void Put(CdrWriter& w, const PoseStamped& m) {
  Put(w, m.header);
  Put(w, m.pose.position);
  Put(w, m.pose.orientation);
}
void Get(CdrReader& r, PoseStamped& m) {
  Get(r, m.header);
  Get(r, m.pose.position);
  Get(r, m.pose.orientation);
}

}  // namespace

Time Time::FromNs(int64_t ns) {
  Time t;
  int64_t s = ns / 1'000'000'000, n = ns % 1'000'000'000;
  if (n < 0) n += 1'000'000'000, --s;
  t.sec = static_cast<int32_t>(s);
  t.nanosec = static_cast<uint32_t>(n);
  return t;
}

std::string ShortTypeName(const std::string& name) {
  if (auto p = name.find("/msg/"); p != std::string::npos) return name.substr(0, p) + "/" + name.substr(p + 5);
  return name;
}

std::string SchemaText(const std::string& name) {
  const auto& defs = Definitions();
  const std::string top = ShortTypeName(name);
  if (!defs.count(top)) return {};
  std::string text = defs.at(top);
  std::set<std::string> seen{top};
  std::function<void(const std::string&)> add = [&](const std::string& type) {
    for (const auto& d : Dependencies(type, defs.at(type))) {
      if (seen.count(d) || !defs.count(d)) continue;
      seen.insert(d);
      text += "================================================================================\nMSG: " + d + "\n" +
              defs.at(d);
      add(d);
    }
  };
  add(top);
  return text;
}

Time StampOf(std::span<const uint8_t> cdr) {
  CdrReader r(cdr);
  Time t;
  t.sec = r.Get<int32_t>();
  t.nanosec = r.Get<uint32_t>();
  return t;
}

Header HeaderOf(std::span<const uint8_t> cdr) {
  CdrReader r(cdr);
  Header h;
  Get(r, h);
  return h;
}

std::vector<uint8_t> Serialize(const Image& m) {
  CdrWriter w;
  Put(w, m.header);
  w.Put(m.height), w.Put(m.width);
  w.String(m.encoding);
  w.Put(m.is_bigendian);
  w.Put(m.step);
  w.Bytes(m.data);
  return w.Take();
}
void Deserialize(std::span<const uint8_t> b, Image& m) {
  CdrReader r(b);
  Get(r, m.header);
  m.height = r.Get<uint32_t>(), m.width = r.Get<uint32_t>();
  m.encoding = r.String();
  m.is_bigendian = r.Get<uint8_t>();
  m.step = r.Get<uint32_t>();
  m.data = r.Bytes();
}

std::vector<uint8_t> Serialize(const CompressedImage& m) {
  CdrWriter w;
  Put(w, m.header);
  w.String(m.format);
  w.Bytes(m.data);
  return w.Take();
}
void Deserialize(std::span<const uint8_t> b, CompressedImage& m) {
  CdrReader r(b);
  Get(r, m.header);
  m.format = r.String();
  m.data = r.Bytes();
}

std::vector<uint8_t> Serialize(const CameraInfo& m) {
  CdrWriter w;
  Put(w, m.header);
  w.Put(m.height), w.Put(m.width);
  w.String(m.distortion_model);
  w.Sequence(m.d);
  w.Array<double>(m.k), w.Array<double>(m.r), w.Array<double>(m.p);
  w.Put(m.binning_x), w.Put(m.binning_y);
  w.Put(m.roi.x_offset), w.Put(m.roi.y_offset), w.Put(m.roi.height), w.Put(m.roi.width);
  w.Bool(m.roi.do_rectify);
  return w.Take();
}
void Deserialize(std::span<const uint8_t> b, CameraInfo& m) {
  CdrReader r(b);
  Get(r, m.header);
  m.height = r.Get<uint32_t>(), m.width = r.Get<uint32_t>();
  m.distortion_model = r.String();
  m.d = r.Sequence<double>();
  for (auto& x : m.k) x = r.Get<double>();
  for (auto& x : m.r) x = r.Get<double>();
  for (auto& x : m.p) x = r.Get<double>();
  m.binning_x = r.Get<uint32_t>(), m.binning_y = r.Get<uint32_t>();
  m.roi.x_offset = r.Get<uint32_t>(), m.roi.y_offset = r.Get<uint32_t>();
  m.roi.height = r.Get<uint32_t>(), m.roi.width = r.Get<uint32_t>();
  m.roi.do_rectify = r.Bool();
}

std::vector<uint8_t> Serialize(const TFMessage& m) {
  CdrWriter w;
  w.Put<uint32_t>(static_cast<uint32_t>(m.transforms.size()));
  for (const auto& t : m.transforms) {
    Put(w, t.header);
    w.String(t.child_frame_id);
    Put(w, t.translation);
    Put(w, t.rotation);
  }
  return w.Take();
}
void Deserialize(std::span<const uint8_t> b, TFMessage& m) {
  CdrReader r(b);
  m.transforms.resize(r.Count());
  for (auto& t : m.transforms) {
    Get(r, t.header);
    t.child_frame_id = r.String();
    Get(r, t.translation);
    Get(r, t.rotation);
  }
}

std::vector<uint8_t> Serialize(const ProjectedSonarImage& m) {
  CdrWriter w;
  Put(w, m.header);
  w.Put(m.ping_info.frequency), w.Put(m.ping_info.sound_speed);
  w.Sequence(m.ping_info.tx_beamwidths), w.Sequence(m.ping_info.rx_beamwidths);
  w.Put<uint32_t>(static_cast<uint32_t>(m.beam_directions.size()));
  for (const auto& v : m.beam_directions) Put(w, v);
  w.Sequence(m.ranges);
  w.Bool(m.image.is_bigendian);
  w.Put(m.image.dtype), w.Put(m.image.beam_count);
  w.Bytes(m.image.data);
  return w.Take();
}
void Deserialize(std::span<const uint8_t> b, ProjectedSonarImage& m) {
  CdrReader r(b);
  Get(r, m.header);
  m.ping_info.frequency = r.Get<float>(), m.ping_info.sound_speed = r.Get<float>();
  m.ping_info.tx_beamwidths = r.Sequence<float>();
  m.ping_info.rx_beamwidths = r.Sequence<float>();
  m.beam_directions.resize(r.Count());
  for (auto& v : m.beam_directions) Get(r, v);
  m.ranges = r.Sequence<float>();
  m.image.is_bigendian = r.Bool();
  m.image.dtype = r.Get<uint32_t>(), m.image.beam_count = r.Get<uint32_t>();
  m.image.data = r.Bytes();
}

std::vector<uint8_t> Serialize(const OculusPing& m) {
  CdrWriter w;
  Put(w, m.header);
  w.Bytes(m.data);
  return w.Take();
}
void Deserialize(std::span<const uint8_t> b, OculusPing& m) {
  CdrReader r(b);
  Get(r, m.header);
  m.data = r.Bytes();
}

std::vector<uint8_t> Serialize(const PoseStamped& m) {
  CdrWriter w;
  Put(w, m);
  return w.Take();
}
void Deserialize(std::span<const uint8_t> b, PoseStamped& m) {
  CdrReader r(b);
  Get(r, m);
}

std::vector<uint8_t> Serialize(const Path& m) {
  CdrWriter w;
  Put(w, m.header);
  w.Put<uint32_t>(static_cast<uint32_t>(m.poses.size()));
  for (const auto& p : m.poses) Put(w, p);
  return w.Take();
}
void Deserialize(std::span<const uint8_t> b, Path& m) {
  CdrReader r(b);
  Get(r, m.header);
  m.poses.resize(r.Count());
  for (auto& p : m.poses) Get(r, p);
}

std::vector<uint8_t> Serialize(const PointCloud2& m) {
  CdrWriter w;
  Put(w, m.header);
  w.Put(m.height), w.Put(m.width);
  w.Put<uint32_t>(static_cast<uint32_t>(m.fields.size()));
  for (const auto& f : m.fields) {
    w.String(f.name);
    w.Put(f.offset), w.Put(f.datatype), w.Put(f.count);
  }
  w.Bool(m.is_bigendian);
  w.Put(m.point_step), w.Put(m.row_step);
  w.Bytes(m.data);
  w.Bool(m.is_dense);
  return w.Take();
}
void Deserialize(std::span<const uint8_t> b, PointCloud2& m) {
  CdrReader r(b);
  Get(r, m.header);
  m.height = r.Get<uint32_t>(), m.width = r.Get<uint32_t>();
  m.fields.resize(r.Count());
  for (auto& f : m.fields) {
    f.name = r.String();
    f.offset = r.Get<uint32_t>(), f.datatype = r.Get<uint8_t>(), f.count = r.Get<uint32_t>();
  }
  m.is_bigendian = r.Bool();
  m.point_step = r.Get<uint32_t>(), m.row_step = r.Get<uint32_t>();
  m.data = r.Bytes();
  m.is_dense = r.Bool();
}

}  // namespace serdp::ros
