// The MCAP writer and reader and the CDR messages: what is written reads back (every
// compression), the layout the spec asks for (magic, header, footer, summary offsets), CRCs
// are checked and a corrupt chunk is named, a file cut short is read up to its last complete
// chunk and says so, and the messages keep every field through CDR.
#include "ros/mcap.h"

#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include "core/error.h"
#include "ros/cdr.h"
#include "ros/convert.h"
#include "ros/messages.h"
#include "test_util.h"

namespace serdp::ros {
namespace {
namespace fs = std::filesystem;

std::vector<uint8_t> Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}
void Spit(const fs::path& p, const std::vector<uint8_t>& b) {
  std::ofstream(p, std::ios::binary)
      .write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

// Random-ish payloads that compress a little, n messages over two channels.
struct Written {
  std::vector<std::pair<uint16_t, std::vector<uint8_t>>> messages;
};
Written WriteFile(const fs::path& path, Compression c, int n, uint64_t chunk_size = 4096) {
  McapWriterOptions o;
  o.compression = c;
  o.chunk_size = chunk_size;
  McapWriter w(path, o);
  const uint16_t s = w.AddSchema("sensor_msgs/msg/Image", "ros2msg", SchemaText("sensor_msgs/msg/Image"));
  const uint16_t a = w.AddChannel(s, "/a", "cdr", {{"k", "v"}});
  const uint16_t b = w.AddChannel(s, "/b", "cdr");
  w.AddMetadata("serdp", {{"wall_epoch_ns", "123"}});
  std::mt19937 rng(7);
  Written out;
  for (int i = 0; i < n; ++i) {
    std::vector<uint8_t> d(static_cast<size_t>(100 + i * 7 % 900));
    for (size_t k = 0; k < d.size(); ++k) d[k] = static_cast<uint8_t>(k % 17 == 0 ? rng() : k);
    const uint16_t ch = i % 3 == 0 ? b : a;
    w.Write(ch, 1000 + static_cast<uint64_t>(i), 1000 + static_cast<uint64_t>(i), d);
    out.messages.push_back({ch, std::move(d)});
  }
  w.Close();
  return out;
}

class Compressions : public ::testing::TestWithParam<Compression> {};

TEST_P(Compressions, WhatIsWrittenReadsBackWithSummaryAndStatistics) {
  const fs::path f = test::TempDir() / "rt.mcap";
  const Written w = WriteFile(f, GetParam(), 200);
  const auto bytes = Slurp(f);
  const uint8_t magic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
  ASSERT_GT(bytes.size(), 16u);
  EXPECT_TRUE(std::equal(magic, magic + 8, bytes.begin()));
  EXPECT_TRUE(std::equal(magic, magic + 8, bytes.end() - 8));
  EXPECT_EQ(bytes[8], 0x01) << "header record first";
  EXPECT_EQ(bytes[bytes.size() - 8 - 29], 0x02) << "footer record last";

  McapReader r(f);
  EXPECT_TRUE(r.has_summary());
  EXPECT_FALSE(r.truncated());
  ASSERT_EQ(r.channels().size(), 2u);
  EXPECT_EQ(r.channels().at(0).topic, "/a");
  EXPECT_EQ(r.channels().at(0).metadata.at("k"), "v");
  EXPECT_EQ(r.SchemaOf(r.channels().at(1))->name, "sensor_msgs/msg/Image");
  EXPECT_EQ(r.metadata().at("serdp").at("wall_epoch_ns"), "123");
  ASSERT_TRUE(r.statistics());
  EXPECT_EQ(r.statistics()->message_count, 200u);
  EXPECT_EQ(r.statistics()->channel_message_counts.at(1), 67u);
  EXPECT_EQ(r.statistics()->message_start_time, 1000u);
  EXPECT_EQ(r.statistics()->message_end_time, 1199u);
  EXPECT_GT(r.statistics()->chunk_count, 5u) << "4 KiB chunks";
  size_t i = 0;
  while (auto m = r.Next()) {
    ASSERT_LT(i, w.messages.size());
    EXPECT_EQ(m->channel_id, w.messages[i].first);
    EXPECT_EQ(m->log_time, 1000 + i);
    ASSERT_EQ(m->data, w.messages[i].second) << "message " << i;
    ++i;
  }
  EXPECT_EQ(i, 200u);
  EXPECT_EQ(r.chunks_read(), static_cast<int64_t>(r.statistics()->chunk_count));
}

INSTANTIATE_TEST_SUITE_P(Mcap, Compressions,
                         ::testing::Values(Compression::kNone, Compression::kZstd, Compression::kLz4),
                         [](const auto& p) {
                           return p.param == Compression::kNone ? std::string("none") : ToString(p.param);
                         });

TEST(Mcap, CrcMismatchNamesTheChunk) {
  const fs::path f = test::TempDir() / "crc.mcap";
  WriteFile(f, Compression::kNone, 60);
  auto bytes = Slurp(f);
  // Find the second chunk record (opcode 0x06 after the first chunk's message indexes) by
  // walking the records, and flip one byte of its message data.
  size_t p = 8, chunks = 0, target = 0;
  while (p + 9 <= bytes.size() && bytes[p] != 0x0F) {
    uint64_t len = 0;
    for (int k = 0; k < 8; ++k) len |= uint64_t{bytes[p + 1 + k]} << (8 * k);
    if (bytes[p] == 0x06 && chunks++ == 1) target = p;
    p += 9 + len;
  }
  ASSERT_GT(target, 0u);
  bytes[target + 9 + 100] ^= 0xff;
  Spit(f, bytes);
  McapReader r(f);
  try {
    while (r.Next()) {
    }
    FAIL() << "corrupt chunk read without error";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("chunk 1 at byte " + std::to_string(target)), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("CRC mismatch"), std::string::npos) << e.what();
  }
}

TEST(Mcap, SummaryCrcIsChecked) {
  const fs::path f = test::TempDir() / "scrc.mcap";
  WriteFile(f, Compression::kZstd, 20);
  auto bytes = Slurp(f);
  bytes[bytes.size() - 8 - 4] ^= 0x01;  // the footer's summary CRC
  Spit(f, bytes);
  EXPECT_THROW(McapReader{f}, FormatError);
}

TEST(Mcap, FileCutShortIsReadUpToItsLastCompleteChunk) {
  const fs::path f = test::TempDir() / "cut.mcap";
  const Written w = WriteFile(f, Compression::kZstd, 300);
  uint64_t full_chunks = 0;
  {
    McapReader r(f);
    full_chunks = r.statistics()->chunk_count;
  }
  auto bytes = Slurp(f);
  // Cut in the middle of the data section: inside some chunk.
  bytes.resize(bytes.size() / 2);
  Spit(f, bytes);
  McapReader r(f);
  EXPECT_FALSE(r.has_summary());
  EXPECT_TRUE(r.truncated());
  size_t n = 0;
  while (auto m = r.Next()) {
    ASSERT_EQ(m->data, w.messages[n].second);
    ++n;
  }
  EXPECT_GT(n, 50u);
  EXPECT_LT(n, 300u);
  EXPECT_GT(r.chunks_read(), 0);
  EXPECT_LT(r.chunks_read(), static_cast<int64_t>(full_chunks));
  EXPECT_NE(r.note().find("no summary"), std::string::npos) << r.note();
  EXPECT_NE(r.note().find(std::to_string(r.chunks_read()) + " complete chunks"), std::string::npos) << r.note();
  EXPECT_EQ(r.channels().size(), 2u) << "channels met while scanning";
}

TEST(Mcap, NotMcapIsAFormatError) {
  const fs::path f = test::TempDir() / "junk.mcap";
  Spit(f, std::vector<uint8_t>(100, 'x'));
  EXPECT_THROW(McapReader{f}, FormatError);
  EXPECT_THROW(McapReader{test::TempDir() / "missing.mcap"}, IoError);
}

TEST(Cdr, AlignmentAndStringsFollowXcdr1) {
  CdrWriter w;
  w.Put<uint8_t>(1);
  w.Put<double>(2.5);  // aligned to 8 from the end of the 4-byte header
  w.String("ab");
  w.Put<uint16_t>(7);
  const auto b = w.Take();
  ASSERT_EQ(b.size(), 4u + 8 + 8 + 4 + 3 + 1 + 2);
  EXPECT_EQ(b[0], 0x00);
  EXPECT_EQ(b[1], 0x01);  // CDR_LE
  EXPECT_EQ(b[4], 1);
  double d;
  std::memcpy(&d, b.data() + 12, 8);
  EXPECT_EQ(d, 2.5);
  EXPECT_EQ(b[20], 3);  // "ab" + NUL
  EXPECT_EQ(b[24], 'a');
  EXPECT_EQ(b[26], 0);
  CdrReader r(b);
  EXPECT_EQ(r.Get<uint8_t>(), 1);
  EXPECT_EQ(r.Get<double>(), 2.5);
  EXPECT_EQ(r.String(), "ab");
  EXPECT_EQ(r.Get<uint16_t>(), 7);
  EXPECT_THROW(r.Get<uint32_t>(), FormatError);
}

TEST(Messages, EveryFieldSurvivesCdr) {
  CameraInfo ci;
  ci.header = {Time::FromNs(1'700'000'000'123'456'789LL), "stereo_left"};
  ci.width = 320, ci.height = 240;
  ci.distortion_model = "plumb_bob";
  ci.d = {0.1, -0.2, 0.001, 0.002, 0.03};
  for (size_t i = 0; i < 9; ++i) ci.k[i] = static_cast<double>(i) + 0.5, ci.r[i] = -static_cast<double>(i);
  for (size_t i = 0; i < 12; ++i) ci.p[i] = static_cast<double>(i) * 3;
  ci.roi.do_rectify = true;
  ci.roi.width = 17;
  const auto ci2 = Deserialize<CameraInfo>(Serialize(ci));
  EXPECT_EQ(ci2.header.stamp.ToNs(), 1'700'000'000'123'456'789LL);
  EXPECT_EQ(ci2.header.frame_id, "stereo_left");
  EXPECT_EQ(ci2.d, ci.d);
  EXPECT_EQ(ci2.k, ci.k);
  EXPECT_EQ(ci2.r, ci.r);
  EXPECT_EQ(ci2.p, ci.p);
  EXPECT_TRUE(ci2.roi.do_rectify);
  EXPECT_EQ(ci2.roi.width, 17u);

  ProjectedSonarImage s;
  s.header.frame_id = "sonar";
  s.ping_info = {1.2e6f, 1500.f, {0.1f, 0.2f}, {0.3f, 0.4f}};
  s.beam_directions = {BeamDirection(-0.5), BeamDirection(0.5)};
  s.ranges = {0.05f, 0.15f, 0.25f};
  s.image = {false, SonarImageData::kUint16, 2, {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12}};
  const auto s2 = Deserialize<ProjectedSonarImage>(Serialize(s));
  EXPECT_EQ(s2.ping_info.frequency, 1.2e6f);
  EXPECT_EQ(s2.ping_info.rx_beamwidths, s.ping_info.rx_beamwidths);
  ASSERT_EQ(s2.beam_directions.size(), 2u);
  EXPECT_NEAR(BearingOf(s2.beam_directions[1]), 0.5, 1e-12);
  EXPECT_EQ(s2.ranges, s.ranges);
  EXPECT_EQ(s2.image.dtype, SonarImageData::kUint16);
  EXPECT_EQ(s2.image.data, s.image.data);

  PointCloud2 pc;
  pc.width = 2;
  pc.fields = {{"x", 0, PointField::kFloat32, 1}, {"intensity", 4, PointField::kFloat32, 1}};
  pc.point_step = 8, pc.row_step = 16;
  pc.data.assign(16, 9);
  const auto pc2 = Deserialize<PointCloud2>(Serialize(pc));
  ASSERT_EQ(pc2.fields.size(), 2u);
  EXPECT_EQ(pc2.fields[1].name, "intensity");
  EXPECT_EQ(pc2.fields[1].offset, 4u);
  EXPECT_EQ(pc2.data, pc.data);
  EXPECT_TRUE(pc2.is_dense);

  Path path;
  path.header.frame_id = "map";
  path.poses.resize(3);
  path.poses[2].pose.position.z = 4;
  path.poses[2].pose.orientation = {0, 0, 1, 0};
  const auto path2 = Deserialize<Path>(Serialize(path));
  ASSERT_EQ(path2.poses.size(), 3u);
  EXPECT_EQ(path2.poses[2].pose.position.z, 4);
  EXPECT_EQ(path2.poses[2].pose.orientation.z, 1);
}

TEST(Messages, SchemaTextsCarryEveryDependencyOnce) {
  const std::string t = SchemaText("marine_acoustic_msgs/msg/ProjectedSonarImage");
  for (const char* dep : {"MSG: std_msgs/Header", "MSG: builtin_interfaces/Time", "MSG: marine_acoustic_msgs/PingInfo",
                          "MSG: geometry_msgs/Vector3", "MSG: marine_acoustic_msgs/SonarImageData"}) {
    const auto p = t.find(dep);
    EXPECT_NE(p, std::string::npos) << dep;
    EXPECT_EQ(t.find(dep, p + 1), std::string::npos) << dep << " twice";
  }
  EXPECT_EQ(t.rfind("std_msgs/Header header\n", 0), 0u) << "top-level definition first";
  EXPECT_NE(SchemaText("tf2_msgs/msg/TFMessage").find("MSG: geometry_msgs/Quaternion"), std::string::npos);
  EXPECT_EQ(SchemaText("foo_msgs/msg/Bar"), "");
}

TEST(Convert, OculusPingSurvivesProjectedSonarImage) {
  oculus::FireConfig fc;
  fc.data_bits = 16;
  oculus::PingContent c;
  c.n_beams = 256;
  c.n_ranges = 50;
  for (int b = 0; b < 256; ++b) c.bearings.push_back(static_cast<int16_t>(-6500 + b * 51));
  for (int i = 0; i < 256 * 50; ++i) c.samples.push_back(static_cast<uint32_t>((i * 37) % 65536));
  c.range_resolution = 0.02;
  c.frequency = 1.2e6;
  c.speed_of_sound_used = 1480;
  const oculus::PingView ping(oculus::MakeShared(oculus::BuildPing(fc, c)));
  const auto m = ToProjectedSonarImage(ping, {});
  ASSERT_EQ(m.ranges.size(), 50u);
  EXPECT_NEAR(m.ranges[3], 3.5 * 0.02, 1e-6) << "bin centres";
  EXPECT_EQ(m.image.dtype, SonarImageData::kUint16);
  const oculus::PingView back(oculus::MakeShared(ToOculusPing(m, 9)));
  EXPECT_EQ(back.n_beams(), 256);
  EXPECT_EQ(back.n_ranges(), 50);
  EXPECT_NEAR(back.range_resolution(), 0.02, 1e-6);
  EXPECT_EQ(back.data_size_bits(), 16);
  EXPECT_EQ(back.bearings_raw(), ping.bearings_raw());
  for (int r = 0; r < 50; r += 7)
    for (int b = 0; b < 256; b += 13) ASSERT_EQ(back.sample(r, b), ping.sample(r, b));
}

}  // namespace
}  // namespace serdp::ros
