// serdp_player --export-mcap checked by the independent reader (npm @mcap/core +
// @foxglove/cdr under Debian's nodejs): every topic and schema, message counts equal to the
// .mov's frame and ping counts, the first image pixel for pixel, the first sonar image's
// ranges and beam angles against the ping. Then the MCAP read back through input::Open
// (png/lz4, jpeg), and the bad inputs: a file cut short, a corrupt chunk, unknown schemas.
#include "ros/export/export.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <cmath>
#include <fstream>
#include <map>

#include "core/error.h"
#include "core/error_kinds.h"
#include "input/input.h"
#include "ros/mcap.h"
#include "ros/messages.h"
#include "ros_test_util.h"
#include "test_util.h"

namespace serdp::ros {
namespace {
namespace fs = std::filesystem;
using Lines = std::vector<std::vector<std::string>>;

std::vector<uint8_t> Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

const std::vector<std::string>* FindLine(const Lines& lines, const std::string& key, const std::string& second = "") {
  for (const auto& l : lines)
    if (l[0] == key && (second.empty() || (l.size() > 1 && l[1] == second))) return &l;
  return nullptr;
}

// The .mov's first stereo pair and first ping, through the input layer.
struct FirstSamples {
  std::optional<input::Frame> frame;
  std::optional<input::Ping> ping;
  std::vector<int64_t> frame_t, ping_t;
};
FirstSamples ReadAll(const fs::path& path, input::ImageMode mode = input::ImageMode::kAsRecorded) {
  input::InputOptions o;
  o.image = mode;
  auto in = input::Open(path, o);
  FirstSamples s;
  while (auto x = in->Next()) {
    if (auto* f = std::get_if<input::Frame>(&*x)) {
      if (!s.frame) s.frame = *f;
      s.frame_t.push_back(f->t.ns);
    } else {
      auto& p = std::get<input::Ping>(*x);
      if (!s.ping) s.ping = p;
      s.ping_t.push_back(p.t.ns);
    }
  }
  return s;
}

TEST(Export, IndependentReaderSeesEveryTopicCountAndValue) {
  const auto& mov = test::MakeSimMov("export_mov");
  ASSERT_GT(mov.frames, 10);
  ASSERT_GT(mov.pings, 5);
  const fs::path dir = test::TempDir("export_indep");
  const fs::path out = dir / "rec.mcap";
  std::string log;
  ASSERT_EQ(test::RunCommand((test::ToolDir() / "serdp_player").string() + " '" + mov.path.string() +
                                 "' --export-mcap '" + out.string() + "' -q 2>&1",
                             &log),
            0)
      << log;
  std::string error;
  const Lines lines = test::RunMcapCheck(out, dir, &error);
  ASSERT_TRUE(error.empty()) << error << "\n(the npm packages are installed by scripts/setup into " << test::NpmDir()
                             << ")";
  ASSERT_TRUE(FindLine(lines, "profile"));
  EXPECT_EQ((*FindLine(lines, "profile"))[1], "ros2");
  const auto& flags = *FindLine(lines, "data_end");
  EXPECT_EQ(flags[1], "1");
  EXPECT_EQ(flags[3], "1") << "footer";
  EXPECT_EQ(flags[5], "1") << "messages in log-time order";
  const auto& stats = *FindLine(lines, "statistics");
  const int64_t total = 4 * mov.frames + 2 * mov.pings + 1;
  EXPECT_EQ(std::stoll((*FindLine(lines, "stream_messages"))[1]), total);
  EXPECT_EQ(std::stoll((*FindLine(lines, "indexed_messages"))[1]), total);
  EXPECT_EQ(std::stoll(stats[1]), total);
  EXPECT_EQ(stats[3], "7") << "channels";
  EXPECT_EQ(stats[4], "5") << "schemas (left and right share theirs)";
  EXPECT_EQ(stats[2], stats[5]) << "a chunk index per chunk";
  EXPECT_EQ((*FindLine(lines, "compression"))[1], "zstd");

  const std::map<std::string, std::pair<std::string, int64_t>> expect = {
      {"/stereo/left/image_raw", {"sensor_msgs/msg/Image", mov.frames}},
      {"/stereo/right/image_raw", {"sensor_msgs/msg/Image", mov.frames}},
      {"/stereo/left/camera_info", {"sensor_msgs/msg/CameraInfo", mov.frames}},
      {"/stereo/right/camera_info", {"sensor_msgs/msg/CameraInfo", mov.frames}},
      {"/sonar/image", {"marine_acoustic_msgs/msg/ProjectedSonarImage", mov.pings}},
      {"/sonar/raw", {"serdp_msgs/msg/OculusPing", mov.pings}},
      {"/tf_static", {"tf2_msgs/msg/TFMessage", 1}},
  };
  for (const auto& [topic, e] : expect) {
    const auto* l = FindLine(lines, "channel", topic);
    ASSERT_TRUE(l) << topic;
    EXPECT_EQ((*l)[2], e.first) << topic;
    EXPECT_EQ((*l)[3], "ros2msg") << topic;
    EXPECT_EQ((*l)[4], "cdr") << topic;
    EXPECT_EQ(std::stoll((*l)[5]), e.second) << topic << " (stream)";
    EXPECT_EQ(std::stoll((*l)[6]), e.second) << topic << " (indexed)";
    EXPECT_EQ(std::stoll((*l)[7]), e.second) << topic << " (statistics)";
    EXPECT_EQ((*l)[8], "1") << topic << ": schema text with its dependencies";
    const auto* f = FindLine(lines, "first", topic);
    ASSERT_TRUE(f) << topic;
    ASSERT_EQ(f->size(), 10u) << topic;
    EXPECT_EQ((*f)[9], "0") << topic << ": the CDR decoder used every byte";
  }

  const FirstSamples truth = ReadAll(mov.path);
  ASSERT_TRUE(truth.frame && truth.ping);
  // Stamps: pts + wall epoch, the left frame's instant on both images and camera_infos.
  const std::string frame_stamp = std::to_string(mov.wall_epoch_ns + truth.frame->t.ns);
  for (const char* topic : {"/stereo/left/image_raw", "/stereo/right/image_raw", "/stereo/left/camera_info"}) {
    EXPECT_EQ((*FindLine(lines, "first", topic))[3], frame_stamp) << topic;
    EXPECT_EQ((*FindLine(lines, "first", topic))[5], frame_stamp) << topic << " log time";
  }
  EXPECT_EQ((*FindLine(lines, "first", "/stereo/right/image_raw"))[7], "stereo_right");
  EXPECT_EQ((*FindLine(lines, "first", "/sonar/image"))[3], std::to_string(mov.wall_epoch_ns + truth.ping->t.ns));

  // The first left image, pixel for pixel.
  const auto& img = *FindLine(lines, "image", "/stereo/left/image_raw");
  const cv::Mat& left = truth.frame->left;
  EXPECT_EQ(std::stoi(img[2]), left.cols);
  EXPECT_EQ(std::stoi(img[3]), left.rows);
  EXPECT_EQ(img[4], left.channels() == 3 ? "bgr8" : "mono8");
  const auto pixels = Slurp(img[6]);
  ASSERT_EQ(pixels.size(), left.total() * left.elemSize());
  int64_t differ = 0;
  for (int r = 0; r < left.rows; ++r)
    differ += std::memcmp(left.ptr(r), pixels.data() + static_cast<size_t>(r) * left.cols * left.elemSize(),
                          left.cols * left.elemSize()) != 0;
  EXPECT_EQ(differ, 0) << "rows that differ";

  // The first sonar image against the ping: bin-centre ranges, bearings, frequency, samples.
  const auto view = truth.ping->View();
  ASSERT_TRUE(view);
  const auto& sonar = *FindLine(lines, "sonar", "/sonar/image");
  EXPECT_FLOAT_EQ(std::stof(sonar[2]), static_cast<float>(view->frequency()));
  EXPECT_FLOAT_EQ(std::stof(sonar[3]), static_cast<float>(view->speed_of_sound()));
  EXPECT_EQ(std::stoi(sonar[4]), view->bytes_per_sample() == 1 ? 0 : view->bytes_per_sample() == 2 ? 2 : 4);
  EXPECT_EQ(std::stoi(sonar[5]), view->n_beams());
  EXPECT_EQ(std::stoi(sonar[7]), view->n_beams()) << "tx beam widths";
  const auto& ranges = *FindLine(lines, "ranges");
  ASSERT_EQ(static_cast<int>(ranges.size()) - 1, view->n_ranges());
  for (int i = 0; i < view->n_ranges(); ++i)
    ASSERT_NEAR(std::stod(ranges[static_cast<size_t>(i) + 1]), view->range_of_bin(i) + 0.5 * view->range_resolution(),
                1e-6 * view->max_range())
        << "bin " << i;
  const auto& bearings = *FindLine(lines, "bearings");
  ASSERT_EQ(static_cast<int>(bearings.size()) - 1, view->n_beams());
  for (int b = 0; b < view->n_beams(); ++b)
    ASSERT_NEAR(std::stod(bearings[static_cast<size_t>(b) + 1]), view->bearing_rad(b), 1e-9) << "beam " << b;
  ASSERT_EQ(sonar.size(), 10u);
  const auto samples = Slurp(sonar[9]);
  ASSERT_EQ(samples.size(), static_cast<size_t>(view->n_ranges()) * view->n_beams() * view->bytes_per_sample());
  for (int r = 0; r < view->n_ranges(); ++r) {
    const auto row = view->row(r);
    ASSERT_EQ(std::memcmp(row.data(), samples.data() + static_cast<size_t>(r) * row.size(), row.size()), 0)
        << "row " << r;
  }

  // /tf_static: the right camera one baseline from the left, the sonar beside the head.
  int tfs = 0;
  for (const auto& l : lines)
    if (l[0] == "tf") {
      ++tfs;
      EXPECT_EQ(l[1], "stereo_left");
      const double t = std::hypot(std::stod(l[3]), std::stod(l[4]), std::stod(l[5]));
      const double q = std::sqrt(std::pow(std::stod(l[6]), 2) + std::pow(std::stod(l[7]), 2) +
                                 std::pow(std::stod(l[8]), 2) + std::pow(std::stod(l[9]), 2));
      EXPECT_NEAR(q, 1.0, 1e-9);
      auto in = input::Open(mov.path);
      if (l[2] == "stereo_right") {
        EXPECT_NEAR(t, in->Calibration()->Baseline(), 1e-9);
      }
      if (l[2] == "sonar") {
        EXPECT_NEAR(t, in->Extrinsic()->t.norm(), 1e-9);
      }
    }
  EXPECT_EQ(tfs, 2);
  const auto* md = FindLine(lines, "metadata", "serdp");
  ASSERT_TRUE(md);
  EXPECT_EQ((*md)[2], "calibration,sonar_extrinsic,source,wall_epoch_ns");
}

TEST(Export, PngLz4ReadsBackThroughInputLikeTheMov) {
  const auto& mov = test::MakeSimMov("export_mov");
  const fs::path dir = test::TempDir("export_png");
  const fs::path out = dir / "rec.mcap";
  ExportOptions o;
  o.images = ImageEncoding::kPng;
  o.mcap.compression = Compression::kLz4;
  o.mcap.chunk_size = 256 * 1024;
  {
    auto in = input::Open(mov.path);
    const auto res = ExportMcap(*in, out, o);
    EXPECT_EQ(res.frames, mov.frames);
    EXPECT_EQ(res.pings, mov.pings);
    EXPECT_GT(res.chunks, 1);
  }
  std::string error;
  const Lines lines = test::RunMcapCheck(out, dir, &error);
  ASSERT_TRUE(error.empty()) << error;
  EXPECT_EQ((*FindLine(lines, "compression"))[1], "lz4");
  EXPECT_EQ((*FindLine(lines, "channel", "/stereo/left/image_raw"))[2], "sensor_msgs/msg/CompressedImage");
  EXPECT_EQ((*FindLine(lines, "compressed", "/stereo/left/image_raw"))[2], "png");

  auto a = input::Open(mov.path), b = input::Open(out);
  EXPECT_EQ(b->kind(), "mcap");
  EXPECT_EQ(b->frame_count(), mov.frames);
  EXPECT_EQ(b->cameras(), 2);
  EXPECT_TRUE(b->has_pings());
  EXPECT_EQ(b->WallEpochNs(), mov.wall_epoch_ns);
  ASSERT_TRUE(b->Calibration());
  EXPECT_NEAR(b->Calibration()->Baseline(), a->Calibration()->Baseline(), 1e-12);
  EXPECT_EQ(b->Calibration()->left.fx, a->Calibration()->left.fx);
  ASSERT_TRUE(b->Extrinsic());
  EXPECT_EQ(b->Extrinsic()->t, a->Extrinsic()->t);
  int64_t frames = 0, pings = 0;
  while (true) {
    auto x = a->Next(), y = b->Next();
    ASSERT_EQ(x.has_value(), y.has_value()) << "after " << frames << " frames, " << pings << " pings";
    if (!x) break;
    ASSERT_EQ(x->index(), y->index()) << "the same sample kinds in the same order";
    if (auto* f = std::get_if<input::Frame>(&*x)) {
      const auto& g = std::get<input::Frame>(*y);
      ASSERT_EQ(f->t, g.t) << "frame " << frames;
      ASSERT_TRUE(g.stereo);
      ASSERT_EQ(cv::norm(f->left, g.left, cv::NORM_INF), 0) << "frame " << frames << ": png is lossless";
      ASSERT_EQ(cv::norm(f->right, g.right, cv::NORM_INF), 0) << "frame " << frames;
      ++frames;
    } else {
      const auto& p = std::get<input::Ping>(*x);
      const auto& q = std::get<input::Ping>(*y);
      ASSERT_EQ(p.t, q.t);
      ASSERT_EQ(*p.bytes, *q.bytes) << "ping " << pings << ": /sonar/raw keeps the Oculus bytes";
      ++pings;
    }
  }
  EXPECT_EQ(frames, mov.frames);
  EXPECT_EQ(pings, mov.pings);
  EXPECT_EQ(b->unpaired(), 0);
  // /sonar/image and /tf_static are not read (the camera_infos count as read: they are the
  // calibration of foreign files).
  EXPECT_EQ(b->skipped(), mov.pings + 1);
}

TEST(Export, FromToAndJpegAndProjectedSonar) {
  const auto& mov = test::MakeSimMov("export_mov");
  const fs::path out = test::TempDir("export_jpeg") / "cut.mcap";
  ExportOptions o;
  o.images = ImageEncoding::kJpeg;
  o.from_s = 0.5;
  o.to_s = 1.2;
  {
    auto in = input::Open(mov.path);
    ExportMcap(*in, out, o);
  }
  const FirstSamples truth = ReadAll(mov.path);
  int64_t expect_frames = 0;
  for (auto t : truth.frame_t) expect_frames += t >= 500'000'000 && t <= 1'200'000'000;
  ASSERT_GT(expect_frames, 5);
  input::InputOptions io;
  io.topics.sonar = "/sonar/image";  // the ProjectedSonarImage, rebuilt as an Oculus ping
  auto in = input::Open(out, io);
  int64_t frames = 0, pings = 0;
  while (auto x = in->Next()) {
    if (auto* f = std::get_if<input::Frame>(&*x)) {
      EXPECT_GE(f->t.ns, 500'000'000);
      EXPECT_LE(f->t.ns, 1'200'000'000);
      const auto it = std::find(truth.frame_t.begin(), truth.frame_t.end(), f->t.ns);
      ASSERT_NE(it, truth.frame_t.end());
      ++frames;
    } else {
      const auto& p = std::get<input::Ping>(*x);
      const auto view = p.View();
      ASSERT_TRUE(view) << "ProjectedSonarImage -> Oculus ping";
      ++pings;
    }
  }
  EXPECT_EQ(frames, expect_frames);
  EXPECT_GT(pings, 0);
}

TEST(Export, FileCutShortIsReadUpToTheLastCompleteChunkAndSaysSo) {
  const auto& mov = test::MakeSimMov("export_mov");
  const fs::path dir = test::TempDir("export_cut");
  const fs::path out = dir / "rec.mcap";
  ExportOptions o;
  o.mcap.chunk_size = 128 * 1024;
  {
    auto in = input::Open(mov.path);
    ExportMcap(*in, out, o);
  }
  auto bytes = Slurp(out);
  bytes.resize(bytes.size() * 6 / 10);
  const fs::path cut = dir / "cut.mcap";
  std::ofstream(cut, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  McapReader r(cut);
  EXPECT_TRUE(r.truncated());
  auto in = input::Open(cut);
  int64_t frames = 0;
  while (auto x = in->Next()) frames += std::holds_alternative<input::Frame>(*x);
  EXPECT_GT(frames, mov.frames / 3);
  EXPECT_LT(frames, mov.frames);
  ASSERT_TRUE(in->Calibration()) << "the metadata record precedes the messages";
  std::string log;
  const int rc = test::RunCommand((test::ToolDir() / "serdp_player").string() + " '" + cut.string() +
                                      "' --export-mcap '" + (dir / "again.mcap").string() + "' -q 2>&1",
                                  &log);
  EXPECT_EQ(rc, 0) << log;
  EXPECT_NE(log.find("no summary"), std::string::npos) << log;
  EXPECT_NE(log.find("complete chunks"), std::string::npos) << log;
}

TEST(Export, CorruptChunkIsNamed) {
  const auto& mov = test::MakeSimMov("export_mov");
  const fs::path dir = test::TempDir("export_crc");
  const fs::path out = dir / "rec.mcap";
  ExportOptions o;
  o.mcap.compression = Compression::kNone;
  o.mcap.chunk_size = 256 * 1024;
  {
    auto in = input::Open(mov.path);
    ExportMcap(*in, out, o);
  }
  auto bytes = Slurp(out);
  bytes[bytes.size() / 2] ^= 0x5a;  // inside some chunk's image data
  std::ofstream(out, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  std::string log;
  const int rc = test::RunCommand((test::ToolDir() / "serdp_player").string() + " '" + out.string() +
                                      "' --export-mcap '" + (dir / "again.mcap").string() + "' -q 2>&1",
                                  &log);
  EXPECT_EQ(rc, 65) << log;
  EXPECT_NE(log.find("MCAP chunk "), std::string::npos) << log;
  EXPECT_NE(log.find("CRC mismatch"), std::string::npos) << log;
}

TEST(Import, UnknownSchemaIsAnErrorOnARequestedTopicAndSkippedOnOthers) {
  const fs::path f = test::TempDir("import_schema") / "foreign.mcap";
  {
    McapWriter w(f);
    const uint16_t img = w.AddSchema("sensor_msgs/msg/Image", "ros2msg", SchemaText("sensor_msgs/msg/Image"));
    const uint16_t odd = w.AddSchema("foo_msgs/msg/Bar", "protobuf", "opaque");
    const uint16_t l = w.AddChannel(img, "/cam/left/image_raw", "cdr");
    const uint16_t r = w.AddChannel(img, "/cam/right/image_raw", "cdr");
    const uint16_t x = w.AddChannel(odd, "/bar", "protobuf");
    for (int i = 0; i < 5; ++i) {
      const int64_t t = 2'000'000'000LL + i * 50'000'000LL;
      Image m;
      m.header.stamp = Time::FromNs(t);
      m.width = 8, m.height = 4, m.encoding = i % 2 ? "rgb8" : "mono8";
      m.step = m.width * (i % 2 ? 3 : 1);
      m.data.assign(static_cast<size_t>(m.step) * m.height, static_cast<uint8_t>(10 * i));
      if (i % 2) m.data[0] = 200, m.data[2] = 7;  // R, B of pixel 0
      w.Write(l, static_cast<uint64_t>(t), static_cast<uint64_t>(t), Serialize(m));
      m.header.stamp = Time::FromNs(t + 2'000'000);  // 2 ms later: within 1/120 s
      w.Write(r, static_cast<uint64_t>(t), static_cast<uint64_t>(t), Serialize(m));
      const std::vector<uint8_t> junk(20, 1);
      w.Write(x, static_cast<uint64_t>(t), static_cast<uint64_t>(t), junk);
    }
    w.Close();
  }
  input::InputOptions o;
  o.pings = false;
  auto in = input::Open(f, o);
  EXPECT_EQ(in->cameras(), 2) << "default topics: '*left*/image_raw', '*right*/image_raw'";
  EXPECT_FALSE(in->has_pings());
  EXPECT_FALSE(in->WallEpochNs()) << "not written by serdp";
  int frames = 0;
  while (auto s = in->Next()) {
    const auto& fr = std::get<input::Frame>(*s);
    EXPECT_EQ(fr.t.ns, 2'000'000'000LL + frames * 50'000'000LL) << "header stamps, no epoch to remove";
    EXPECT_EQ(fr.t_right.ns - fr.t.ns, 2'000'000);
    if (frames % 2) {
      ASSERT_EQ(fr.left.type(), CV_8UC3);
      EXPECT_EQ(fr.left.at<cv::Vec3b>(0, 0), cv::Vec3b(7, 10 * frames, 200)) << "rgb8 -> BGR";
    } else {
      EXPECT_EQ(fr.left.type(), CV_8UC1);
    }
    ++frames;
  }
  EXPECT_EQ(frames, 5);
  EXPECT_EQ(in->unpaired(), 0);
  EXPECT_EQ(in->skipped(), 5) << "the /bar messages: skipped and counted";

  o.topics.left = "/bar";
  try {
    input::Open(f, o);
    FAIL() << "an unknown schema on a requested topic opened";
  } catch (const InvalidData& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("/bar"), std::string::npos) << what;
    EXPECT_NE(what.find("foo_msgs/msg/Bar"), std::string::npos) << what;
    EXPECT_NE(what.find("protobuf"), std::string::npos) << what;
  }
  o.topics.left = "/nope";
  EXPECT_THROW(input::Open(f, o), InvalidData);
}

}  // namespace
}  // namespace serdp::ros
