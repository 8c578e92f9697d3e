// ROS 1 bag 2.0 reader and ROS 1 deserialization (include/ros/bag.h). bz2 through libbz2,
// lz4 chunks are LZ4 frames (roslz4 writes the frame format), read with liblz4's frame API.
#include "ros/bag.h"

#include <bzlib.h>
#include <lz4frame.h>

#include <cstring>

#include "core/error.h"
#include "core/error_kinds.h"

namespace serdp::ros {
namespace fs = std::filesystem;
namespace {

constexpr char kMagic[] = "#ROSBAG V2.0\n";
constexpr size_t kMagicSize = sizeof(kMagic) - 1;
enum Op : uint8_t {
  kMessage = 0x02,
  kBagHeader = 0x03,
  kIndexData = 0x04,
  kChunk = 0x05,
  kChunkInfo = 0x06,
  kConnection = 0x07
};

template <class T>
T Le(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));  // little endian host (x86-64, arm64)
  return v;
}

// "name=value" fields of a record header (or of a connection record's data).
std::map<std::string, std::string> ParseFields(std::span<const uint8_t> b, const std::string& what) {
  std::map<std::string, std::string> f;
  size_t p = 0;
  while (p < b.size()) {
    if (b.size() - p < 4) throw FormatError(what + ": header field length cut short");
    const uint32_t n = Le<uint32_t>(b.data() + p);
    p += 4;
    if (n > b.size() - p) throw FormatError(what + ": header field of " + std::to_string(n) + " bytes overruns");
    const std::string field(reinterpret_cast<const char*>(b.data() + p), n);
    p += n;
    const auto eq = field.find('=');
    if (eq == std::string::npos) throw FormatError(what + ": header field without '='");
    f[field.substr(0, eq)] = field.substr(eq + 1);
  }
  return f;
}

template <class T>
T Field(const std::map<std::string, std::string>& f, const std::string& name, const std::string& what) {
  auto it = f.find(name);
  if (it == f.end() || it->second.size() != sizeof(T))
    throw FormatError(what + ": no " + std::to_string(sizeof(T)) + "-byte field '" + name + "'");
  return Le<T>(reinterpret_cast<const uint8_t*>(it->second.data()));
}

std::vector<uint8_t> Decompress(const std::string& how, std::span<const uint8_t> in, uint32_t size,
                                const std::string& what) {
  std::vector<uint8_t> out(size);
  if (how == "none") {
    if (in.size() != size)
      throw FormatError(what + ": uncompressed chunk of " + std::to_string(in.size()) + " bytes, header says " +
                        std::to_string(size));
    std::memcpy(out.data(), in.data(), in.size());
    return out;
  }
  if (how == "bz2") {
    unsigned int n = size;
    const int rc = BZ2_bzBuffToBuffDecompress(reinterpret_cast<char*>(out.data()), &n,
                                              const_cast<char*>(reinterpret_cast<const char*>(in.data())),
                                              static_cast<unsigned int>(in.size()), 0, 0);
    if (rc != BZ_OK || n != size)
      throw FormatError(what + ": bz2 data does not decompress to " + std::to_string(size) + " bytes (bzip2 error " +
                        std::to_string(rc) + ")");
    return out;
  }
  if (how == "lz4") {
    LZ4F_dctx* ctx = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION))) throw Error("lz4: no decompression context");
    size_t done = 0, used = 0, ret = 1;
    while (ret != 0 && used < in.size()) {
      size_t dst = out.size() - done, src = in.size() - used;
      ret = LZ4F_decompress(ctx, out.data() + done, &dst, in.data() + used, &src, nullptr);
      if (LZ4F_isError(ret)) {
        LZ4F_freeDecompressionContext(ctx);
        throw FormatError(what + ": lz4: " + LZ4F_getErrorName(ret));
      }
      done += dst;
      used += src;
      if (dst == 0 && src == 0) break;
    }
    LZ4F_freeDecompressionContext(ctx);
    if (done != size)
      throw FormatError(what + ": lz4 data decompresses to " + std::to_string(done) + " bytes, not " +
                        std::to_string(size));
    return out;
  }
  throw FormatError(what + ": unsupported chunk compression '" + how + "' (none, bz2, lz4)");
}

// Little-endian cursor over a ROS 1 message.
class Ros1Cursor {
 public:
  Ros1Cursor(std::span<const uint8_t> b, const char* type) : b_(b), type_(type) {}
  template <class T>
  T Get() {
    Need(sizeof(T));
    T v = Le<T>(b_.data() + p_);
    p_ += sizeof(T);
    return v;
  }
  uint32_t Length(size_t element) {
    const uint32_t n = Get<uint32_t>();
    if (element > 0 && n > (b_.size() - p_) / element)
      throw FormatError(std::string(type_) + ": array of " + std::to_string(n) + " elements overruns the message");
    return n;
  }
  std::string String() {
    const uint32_t n = Length(1);
    std::string s(reinterpret_cast<const char*>(b_.data() + p_), n);
    p_ += n;
    return s;
  }
  std::vector<uint8_t> Bytes() {
    const uint32_t n = Length(1);
    std::vector<uint8_t> v(b_.begin() + static_cast<std::ptrdiff_t>(p_),
                           b_.begin() + static_cast<std::ptrdiff_t>(p_ + n));
    p_ += n;
    return v;
  }
  template <class T>
  std::vector<T> Array() {
    std::vector<T> v(Length(sizeof(T)));
    for (auto& x : v) x = Get<T>();
    return v;
  }
  Header ReadHeader() {
    Header h;
    Get<uint32_t>();  // seq
    h.stamp.sec = static_cast<int32_t>(Get<uint32_t>());
    h.stamp.nanosec = Get<uint32_t>();
    h.frame_id = String();
    return h;
  }

 private:
  void Need(size_t n) const {
    if (b_.size() - p_ < n) throw FormatError(std::string(type_) + ": message cut short");
  }
  std::span<const uint8_t> b_;
  const char* type_;
  size_t p_ = 0;
};

}  // namespace

BagReader::BagReader(const fs::path& path) : path_(path) {
  std::error_code ec;
  size_ = fs::file_size(path, ec);
  in_.open(path, std::ios::binary);
  if (ec || !in_) throw NoInputError(path.string() + ": cannot open the bag");
  char magic[kMagicSize] = {};
  in_.read(magic, kMagicSize);
  if (!in_ || std::memcmp(magic, kMagic, kMagicSize) != 0) {
    const std::string got(magic, strnlen(magic, kMagicSize));
    if (got.rfind("#ROSBAG V", 0) == 0)
      throw FormatError(path.string() + ": ROS bag version '" + got.substr(9, 3) + "' (serdp reads 2.0)");
    throw FormatError(path.string() + ": not a ROS bag (no \"#ROSBAG V2.0\" magic)");
  }
  pos_ = kMagicSize;
  Record r;
  if (!ReadRecord(r) || r.fields.count("op") == 0 || r.fields.at("op") != std::string(1, char{kBagHeader}))
    throw FormatError(path.string() + ": no bag header record after the magic");
  index_pos_ = Field<uint64_t>(r.fields, "index_pos", path.string() + " bag header");
  last_complete_chunk_end_ = pos_;
  if (index_pos_ > pos_ && index_pos_ < size_) {
    try {
      ReadIndex(index_pos_);
      indexed_ = true;
    } catch (const FormatError&) {
      connections_.clear();
      counts_.clear();
    }
    in_.clear();
  }
  truncated_ = false;
  in_.seekg(static_cast<std::streamoff>(pos_));
}

void BagReader::ReadIndex(uint64_t index_pos) {
  const uint64_t keep = pos_;
  pos_ = index_pos;
  in_.seekg(static_cast<std::streamoff>(pos_));
  Record r;
  while (ReadRecord(r)) {
    const uint8_t op = static_cast<uint8_t>(r.fields["op"].empty() ? 0 : r.fields["op"][0]);
    if (op == kConnection) {
      TakeConnection(r);
    } else if (op == kChunkInfo) {
      const std::string what = path_.string() + " chunk info at " + std::to_string(r.offset);
      if (r.data.size() % 8 != 0) throw FormatError(what + ": data not a list of (conn, count)");
      for (size_t i = 0; i + 8 <= r.data.size(); i += 8)
        counts_[Le<uint32_t>(r.data.data() + i)] += Le<uint32_t>(r.data.data() + i + 4);
    } else {
      throw FormatError(path_.string() + ": unexpected record in the index section");
    }
  }
  if (truncated_) throw FormatError(path_.string() + ": index section cut short");
  pos_ = keep;
}

bool BagReader::ReadRecord(Record& r) {
  r.offset = pos_;
  if (pos_ >= size_) return false;
  auto incomplete = [&] {
    truncated_ = true;
    return false;
  };
  if (size_ - pos_ < 4) return incomplete();
  uint8_t len[4];
  in_.seekg(static_cast<std::streamoff>(pos_));
  in_.read(reinterpret_cast<char*>(len), 4);
  const uint32_t hlen = Le<uint32_t>(len);
  if (hlen > size_ - pos_ - 4 || size_ - pos_ - 4 - hlen < 4) return incomplete();
  std::vector<uint8_t> header(hlen);
  in_.read(reinterpret_cast<char*>(header.data()), hlen);
  in_.read(reinterpret_cast<char*>(len), 4);
  const uint32_t dlen = Le<uint32_t>(len);
  if (dlen > size_ - pos_ - 8 - hlen) return incomplete();
  r.data.resize(dlen);
  in_.read(reinterpret_cast<char*>(r.data.data()), dlen);
  if (!in_) throw IoError(path_.string() + ": read failed at offset " + std::to_string(pos_));
  r.fields = ParseFields(header, path_.string() + " record at " + std::to_string(pos_));
  pos_ += 8 + uint64_t{hlen} + dlen;
  return true;
}

void BagReader::TakeConnection(const Record& r) {
  const std::string what = path_.string() + " connection record at " + std::to_string(r.offset);
  BagConnection c;
  c.id = Field<uint32_t>(r.fields, "conn", what);
  auto f = ParseFields(r.data, what);
  c.topic = f.count("topic") ? f["topic"] : r.fields.count("topic") ? r.fields.at("topic") : "";
  c.type = f["type"];
  c.md5sum = f["md5sum"];
  c.message_definition = f["message_definition"];
  connections_[c.id] = std::move(c);
}

bool BagReader::NextChunk() {
  Record r;
  while (!done_) {
    // The index section starts at index_pos: no chunks after it.
    if (indexed_ && pos_ >= index_pos_) break;
    if (!ReadRecord(r)) break;
    const uint8_t op = static_cast<uint8_t>(r.fields["op"].empty() ? 0 : r.fields["op"][0]);
    if (op == kConnection) {
      TakeConnection(r);
    } else if (op == kChunk) {
      const std::string what = path_.string() + ": chunk at offset " + std::to_string(r.offset);
      chunk_ = Decompress(r.fields["compression"], r.data, Field<uint32_t>(r.fields, "size", what), what);
      chunk_pos_ = 0;
      ++chunks_read_;
      last_complete_chunk_end_ = pos_;
      return true;
    }
    // index data, chunk info: the index is read up front.
  }
  done_ = true;
  return false;
}

std::optional<BagMessage> BagReader::Next() {
  for (;;) {
    while (chunk_pos_ < chunk_.size()) {
      const std::string what = path_.string() + ": record in chunk " + std::to_string(chunks_read_);
      auto rest = std::span<const uint8_t>(chunk_).subspan(chunk_pos_);
      if (rest.size() < 8) throw FormatError(what + ": cut short");
      const uint32_t hlen = Le<uint32_t>(rest.data());
      if (hlen > rest.size() - 8) throw FormatError(what + ": header overruns the chunk");
      const uint32_t dlen = Le<uint32_t>(rest.data() + 4 + hlen);
      if (dlen > rest.size() - 8 - hlen) throw FormatError(what + ": data overruns the chunk");
      Record r;
      r.fields = ParseFields(rest.subspan(4, hlen), what);
      chunk_pos_ += 8 + size_t{hlen} + dlen;
      const auto data = rest.subspan(8 + hlen, dlen);
      const uint8_t op = static_cast<uint8_t>(r.fields["op"].empty() ? 0 : r.fields["op"][0]);
      if (op == kConnection) {
        r.data.assign(data.begin(), data.end());
        TakeConnection(r);
      } else if (op == kMessage) {
        BagMessage m;
        m.conn = Field<uint32_t>(r.fields, "conn", what);
        const uint64_t t = Field<uint64_t>(r.fields, "time", what);
        m.time.sec = static_cast<int32_t>(t & 0xffffffffu);
        m.time.nanosec = static_cast<uint32_t>(t >> 32);
        m.data.assign(data.begin(), data.end());
        return m;
      }
    }
    if (!NextChunk()) return std::nullopt;
  }
}

std::string BagReader::note() const {
  if (!truncated_ && indexed_) return {};
  std::string s = path_.string() + ": ";
  s += truncated_ ? "cut short" : "no index (the bag was not closed)";
  return s + ": read " + std::to_string(chunks_read_) + " complete chunks, up to offset " +
         std::to_string(last_complete_chunk_end_) + " of " + std::to_string(size_) + " bytes";
}

void DeserializeRos1(std::span<const uint8_t> b, Image& m) {
  Ros1Cursor c(b, "sensor_msgs/Image");
  m.header = c.ReadHeader();
  m.height = c.Get<uint32_t>();
  m.width = c.Get<uint32_t>();
  m.encoding = c.String();
  m.is_bigendian = c.Get<uint8_t>();
  m.step = c.Get<uint32_t>();
  m.data = c.Bytes();
}

void DeserializeRos1(std::span<const uint8_t> b, CompressedImage& m) {
  Ros1Cursor c(b, "sensor_msgs/CompressedImage");
  m.header = c.ReadHeader();
  m.format = c.String();
  m.data = c.Bytes();
}

void DeserializeRos1(std::span<const uint8_t> b, CameraInfo& m) {
  Ros1Cursor c(b, "sensor_msgs/CameraInfo");
  m.header = c.ReadHeader();
  m.height = c.Get<uint32_t>();
  m.width = c.Get<uint32_t>();
  m.distortion_model = c.String();
  m.d = c.Array<double>();
  for (auto& x : m.k) x = c.Get<double>();
  for (auto& x : m.r) x = c.Get<double>();
  for (auto& x : m.p) x = c.Get<double>();
  m.binning_x = c.Get<uint32_t>();
  m.binning_y = c.Get<uint32_t>();
  m.roi.x_offset = c.Get<uint32_t>();
  m.roi.y_offset = c.Get<uint32_t>();
  m.roi.height = c.Get<uint32_t>();
  m.roi.width = c.Get<uint32_t>();
  m.roi.do_rectify = c.Get<uint8_t>() != 0;
}

void DeserializeRos1(std::span<const uint8_t> b, OculusPing& m) {
  Ros1Cursor c(b, "serdp_msgs/OculusPing");
  m.header = c.ReadHeader();
  m.data = c.Bytes();
}

// marine_acoustic_msgs (ROS 1): the same fields as its ROS 2 definition.
void DeserializeRos1(std::span<const uint8_t> b, ProjectedSonarImage& m) {
  Ros1Cursor c(b, "marine_acoustic_msgs/ProjectedSonarImage");
  m.header = c.ReadHeader();
  m.ping_info.frequency = c.Get<float>();
  m.ping_info.sound_speed = c.Get<float>();
  m.ping_info.tx_beamwidths = c.Array<float>();
  m.ping_info.rx_beamwidths = c.Array<float>();
  m.beam_directions.resize(c.Length(24));
  for (auto& v : m.beam_directions) {
    v.x = c.Get<double>();
    v.y = c.Get<double>();
    v.z = c.Get<double>();
  }
  m.ranges = c.Array<float>();
  m.image.is_bigendian = c.Get<uint8_t>() != 0;
  m.image.dtype = c.Get<uint32_t>();
  m.image.beam_count = c.Get<uint32_t>();
  m.image.data = c.Bytes();
}

// tf2_msgs/TFMessage: geometry_msgs/TransformStamped[] (header, child_frame_id, transform).
void DeserializeRos1(std::span<const uint8_t> b, TFMessage& m) {
  Ros1Cursor c(b, "tf2_msgs/TFMessage");
  m.transforms.resize(c.Length(4 + 12 + 4 + 4 + 56));
  for (auto& t : m.transforms) {
    t.header = c.ReadHeader();
    t.child_frame_id = c.String();
    t.translation = {c.Get<double>(), c.Get<double>(), c.Get<double>()};
    t.rotation.x = c.Get<double>();
    t.rotation.y = c.Get<double>();
    t.rotation.z = c.Get<double>();
    t.rotation.w = c.Get<double>();
  }
}

Header Ros1HeaderOf(std::span<const uint8_t> b) { return Ros1Cursor(b, "std_msgs/Header").ReadHeader(); }

Time Ros1StampOf(std::span<const uint8_t> b) {
  Ros1Cursor c(b, "std_msgs/Header");
  c.Get<uint32_t>();
  Time t;
  t.sec = static_cast<int32_t>(c.Get<uint32_t>());
  t.nanosec = c.Get<uint32_t>();
  return t;
}

}  // namespace serdp::ros
