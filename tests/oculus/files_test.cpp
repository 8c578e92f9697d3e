// Raw and .oculus files, the stream framer, the synthetic scene, the fan image and the
// fuzz entry point (short in-suite run over random and mutated inputs).
#include "oculus/files.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <fstream>
#include <iterator>
#include <random>

#include "core/error.h"
#include "oculus/fan_image.h"
#include "oculus/framer.h"
#include "oculus/fuzz_entry.h"
#include "oculus/simulator.h"
#include "test_util.h"

namespace serdp::oculus {
namespace {

Bytes ReadAll(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), {});
}

void WriteAll(const std::filesystem::path& p, const Bytes& b) {
  std::ofstream out(p, std::ios::binary);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

// Small synthetic pings with distinct ids and data sizes.
std::vector<Bytes> SomePings(int n) {
  auto src = MakeSyntheticSource();
  std::vector<Bytes> out;
  for (int i = 0; i < n; ++i) {
    FireConfig cfg;
    cfg.range_m = 0.5 + 0.25 * i;
    cfg.data_bits = i % 3 == 2 ? 32 : i % 2 ? 16 : 8;
    cfg.gain_per_row = i % 2 == 1;
    cfg.version = cfg.data_bits == 32 ? 2 : 1 + i % 2;
    PingContent c = ToPingContent(src->Render(cfg, 256, Timestamp(0)), cfg);
    c.ping_id = 1000 + static_cast<uint32_t>(i);
    out.push_back(BuildPing(cfg, c));
  }
  return out;
}

TEST(Framer, ResyncsOnGarbageAndKeepsOrder) {
  const auto pings = SomePings(4);
  Bytes stream;
  const Bytes garbage = {0x00, 0x53, 0x00, 0x4f, 0x53, 0x53};  // contains lone 'S' bytes
  for (const Bytes& p : pings) {
    stream.insert(stream.end(), garbage.begin(), garbage.end());
    stream.insert(stream.end(), p.begin(), p.end());
  }
  // Feed in awkward chunk sizes.
  StreamFramer f;
  std::vector<SharedBytes> got;
  for (size_t off = 0; off < stream.size(); off += 777) {
    f.Push(std::span<const uint8_t>(stream).subspan(off, std::min<size_t>(777, stream.size() - off)));
    while (auto m = f.Pop()) got.push_back(*m);
  }
  ASSERT_EQ(got.size(), pings.size());
  for (size_t i = 0; i < pings.size(); ++i) EXPECT_EQ(*got[i], pings[i]);
  EXPECT_EQ(f.stats().resyncs, 4u);
  EXPECT_EQ(f.stats().skipped_bytes, 4 * garbage.size());
  EXPECT_EQ(f.pending(), 0u);
}

TEST(RawFile, WriteReadWithGarbageAndTruncation) {
  const auto dir = test::TempDir("raw");
  const auto pings = SomePings(5);
  const auto path = dir / "pings.raw";
  {
    RawStreamWriter w(path);
    for (const Bytes& p : pings) w.Write(p);
    w.Close();
  }
  EXPECT_EQ(DetectSonarFileType(path), SonarFileType::kRaw);
  {
    SonarFileReader r(path);
    for (const Bytes& p : pings) {
      auto rec = r.Next();
      ASSERT_TRUE(rec);
      EXPECT_EQ(*rec->message, p);
      EXPECT_FALSE(rec->unix_time);
    }
    EXPECT_FALSE(r.Next());
    EXPECT_EQ(r.stats().messages, 5u);
    EXPECT_EQ(r.stats().resyncs, 0u);
  }
  // Garbage between messages and a truncated tail.
  Bytes bytes = ReadAll(path);
  const size_t second = pings[0].size();
  bytes.insert(bytes.begin() + static_cast<std::ptrdiff_t>(second), 1234, 0xAB);
  bytes.resize(bytes.size() - 10);
  WriteAll(path, bytes);
  RawStreamReader r(path);
  std::vector<SonarRecord> recs;
  while (auto rec = r.Next()) recs.push_back(*rec);
  ASSERT_EQ(recs.size(), 4u);
  EXPECT_EQ(*recs[1].message, pings[1]);
  EXPECT_EQ(recs[1].file_offset, second + 1234);
  EXPECT_EQ(r.stats().resyncs, 1u);
  EXPECT_EQ(r.stats().skipped_bytes, 1234u);
  EXPECT_TRUE(r.stats().truncated);
}

// A capture that starts mid-stream: the tail of a ping (which itself holds an "SO" with a
// plausible size), random bytes and a lone magic before the first whole message.
TEST(RawFile, GarbageBeforeTheFirstMessageIsSkippedAndCounted) {
  const auto dir = test::TempDir();
  const auto pings = SomePings(3);
  Bytes lead(pings[0].end() - 300, pings[0].end());
  std::mt19937 rng(5);
  for (int i = 0; i < 777; ++i) lead.push_back(static_cast<uint8_t>(rng() % 0x50));                // no 0x53: no magic
  const Bytes fake_magic = {0x53, 0x4f, 0, 0, 0, 0, 0x23, 0, 2, 0, 0xff, 0xff, 0xff, 0x00, 0, 0};  // too long
  lead.insert(lead.end(), fake_magic.begin(), fake_magic.end());
  Bytes bytes = lead;
  for (const Bytes& p : pings) bytes.insert(bytes.end(), p.begin(), p.end());
  const auto path = dir / "midstream.raw";
  WriteAll(path, bytes);
  EXPECT_EQ(FindFirstMessage(path), std::optional<uint64_t>(lead.size()));
  EXPECT_EQ(DetectSonarFileType(path), SonarFileType::kRaw);
  SonarFileReader r(path);
  std::vector<SonarRecord> recs;
  while (auto rec = r.Next()) recs.push_back(*rec);
  ASSERT_EQ(recs.size(), 3u);
  for (size_t i = 0; i < 3; ++i) EXPECT_EQ(*recs[i].message, pings[i]) << i;
  EXPECT_EQ(recs[0].file_offset, lead.size());
  EXPECT_EQ(r.stats().resyncs, 1u);
  EXPECT_EQ(r.stats().skipped_bytes, lead.size());
  EXPECT_FALSE(r.stats().truncated);
  // Garbage alone, or a message cut short, is still no sonar file.
  WriteAll(dir / "cut.raw", Bytes(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(lead.size() + 100)));
  EXPECT_FALSE(FindFirstMessage(dir / "cut.raw"));
  EXPECT_THROW(SonarFileReader(dir / "cut.raw"), FormatError);
}

TEST(RawFile, RealPingReadsBack) {
  SERDP_REQUIRE_SHARED("oculus/one_ping_8bit.raw");
  SonarFileReader r(test::SharedDataDir() / "oculus/one_ping_8bit.raw");
  auto rec = r.Next();
  ASSERT_TRUE(rec);
  EXPECT_EQ(rec->message->size(), 182016u);
  EXPECT_EQ(PingView(rec->message).image_sum(), 10052524u);
  EXPECT_FALSE(r.Next());
}

TEST(OculusLog, RoundTripCompressedAndPlainWithOtherItems) {
  const auto dir = test::TempDir("log");
  const auto pings = SomePings(4);
  for (bool compress : {false, true}) {
    const auto path = dir / (compress ? "z.oculus" : "plain.oculus");
    {
      OculusLogWriter w(path, 1700000000.25, compress);
      for (size_t i = 0; i < pings.size(); ++i) {
        w.Write(pings[i], 1700000000.5 + static_cast<double>(i));
        const uint8_t stamp[16] = {1, 0, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0, 0, 0, 0, 0};
        w.WriteItem(kOculusRecordSonarStamp, 0, 1700000000.5, stamp);
      }
      w.Close();
    }
    const Bytes file = ReadAll(path);
    EXPECT_EQ(file[0], 0x44);
    EXPECT_EQ(file[3], 0x11);
    EXPECT_EQ(file[48], 0xdd);  // first item magic
    EXPECT_EQ(file[48 + 24], compress ? 1 : 0);
    EXPECT_EQ(DetectSonarFileType(path), SonarFileType::kOculusV1);
    OculusLogReader r(path);
    EXPECT_EQ(r.header().source, "Oculus");
    EXPECT_EQ(r.header().version, 1);
    EXPECT_DOUBLE_EQ(r.header().time, 1700000000.25);
    for (size_t i = 0; i < pings.size(); ++i) {
      auto rec = r.Next();
      ASSERT_TRUE(rec) << i;
      EXPECT_EQ(*rec->message, pings[i]);
      EXPECT_DOUBLE_EQ(*rec->unix_time, 1700000000.5 + static_cast<double>(i));
    }
    EXPECT_FALSE(r.Next());
    EXPECT_EQ(r.stats().skipped_items, 4u);
    EXPECT_EQ(r.stats().bad_items, 0u);
    // Item sizes: originalSize = the message, payloadSize = what follows (qCompress'ed or not).
    auto u32 = [&](size_t off) {
      return static_cast<uint32_t>(file[off] | (file[off + 1] << 8) | (file[off + 2] << 16) | (file[off + 3] << 24));
    };
    EXPECT_EQ(u32(48 + 28), pings[0].size());
    EXPECT_EQ(u32(48 + 32), compress ? QCompress(pings[0]).size() : pings[0].size());
  }
}

TEST(OculusLog, DamagedItemIsSkippedAndCounted) {
  const auto dir = test::TempDir("log_bad");
  const auto pings = SomePings(3);
  const auto path = dir / "bad.oculus";
  {
    OculusLogWriter w(path, 0, false);
    for (const Bytes& p : pings) w.Write(p, 1.0);
  }
  Bytes b = ReadAll(path);
  b[48] = 0;  // break the first item's magic
  WriteAll(path, b);
  OculusLogReader r(path);
  auto rec = r.Next();
  ASSERT_TRUE(rec);
  EXPECT_EQ(*rec->message, pings[1]);
  EXPECT_EQ(r.stats().bad_items, 1u);

  // Bad file headers are FormatErrors with the reason.
  b = ReadAll(path);
  b[4] = 47;
  WriteAll(path, b);
  try {
    OculusLogReader bad(path);
    FAIL() << "no exception";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("header size 47"), std::string::npos) << e.what();
  }
}

TEST(Files, UnreadableAndUnknownFiles) {
  const auto dir = test::TempDir("files");
  EXPECT_THROW(SonarFileReader{dir / "missing.raw"}, IoError);
  EXPECT_THROW(SonarFileReader{dir}, IoError);
  WriteAll(dir / "text.raw", Bytes{'h', 'e', 'l', 'l', 'o'});
  EXPECT_THROW(SonarFileReader(dir / "text.raw"), FormatError);
  Bytes sqlite(100, 0);
  std::memcpy(sqlite.data(), "SQLite format 3", 16);
  WriteAll(dir / "v2.oculus", sqlite);
  EXPECT_EQ(DetectSonarFileType(dir / "v2.oculus"), SonarFileType::kOculusV2Sqlite);
  EXPECT_THROW(SonarFileReader(dir / "v2.oculus"), FormatError);
  EXPECT_THROW(RawStreamWriter(dir / "no" / "such" / "dir.raw"), IoError);
}

TEST(Zlib, QCompressRoundTripAndCorruption) {
  Bytes data(10000);
  for (size_t i = 0; i < data.size(); ++i) data[i] = static_cast<uint8_t>(i * 7 % 13);
  const Bytes z = QCompress(data);
  EXPECT_EQ(z[0], 0);
  EXPECT_EQ(z[2], 0x27);  // 10000 = 0x2710, big-endian
  EXPECT_EQ(QUncompress(z), data);
  Bytes bad = z;
  bad[bad.size() / 2] ^= 0xff;
  EXPECT_THROW(QUncompress(bad), FormatError);
  EXPECT_THROW(QUncompress(std::span<const uint8_t>(z).first(z.size() / 2)), FormatError);
}

// The synthetic scene follows the sonar model: geometry of the seabed and target returns.
TEST(SyntheticScene, SeabedAndTargetAppearWhereGeometrySaysAndGainOrders) {
  SyntheticSceneOptions o;
  o.spheres = {{0.0, 0.7, 2.5, 0.1, 1.0}};
  o.wall_distance_m = 0;
  o.noise_sigma = 0;
  auto src = MakeSyntheticSource(o);
  FireConfig cfg;
  cfg.range_m = 4.0;
  SonarImage img = src->Render(cfg, 256, Timestamp(0));
  img.Validate();
  ASSERT_EQ(img.n_beams, 256);
  EXPECT_EQ(img.n_ranges, 1000);  // resolution max(2.842 mm, 4 m / 1000)
  EXPECT_DOUBLE_EQ(img.range_resolution, 0.004);
  EXPECT_EQ(img.BearingsCentiDeg().front(), -3000);
  EXPECT_EQ(img.BearingsCentiDeg().back(), 3000);
  // Seabed: the lowest ray (tilt 15 + 6 deg) meets it at h / sin(21 deg); nothing earlier
  // at the edge beams (the sphere is in the middle).
  const double first = o.sonar_height_m / std::sin((o.tilt_down_deg + 6.0) * M_PI / 180.0);
  const int b = 10;  // a port-side beam away from the sphere
  int first_bin = -1;
  for (int r = 0; r < img.n_ranges; ++r)
    if (img.at(r, b) > 0.05f) {
      first_bin = r;
      break;
    }
  ASSERT_GE(first_bin, 0);
  // The beam is off-axis (bearing ~ -28 deg), which lengthens the slant range a little.
  const double th = img.bearings[b];
  const double phi = (o.tilt_down_deg + 6.0) * M_PI / 180.0;
  // Down component of the ray direction in the level frame for the lowest elevation.
  const double ey = std::sin(6.0 * M_PI / 180.0) * std::cos(o.tilt_down_deg * M_PI / 180.0) +
                    std::cos(6.0 * M_PI / 180.0) * std::cos(th) * std::sin(o.tilt_down_deg * M_PI / 180.0);
  const double expect = o.sonar_height_m / ey;
  EXPECT_GT(expect, first);
  (void)phi;
  EXPECT_NEAR(first_bin * img.range_resolution, expect, 0.02);
  // Sphere: front surface at |c| - radius on the centre beam, brightest there.
  const double front = std::sqrt(0.7 * 0.7 + 2.5 * 2.5) - 0.1;
  int best_r = 0;
  float best = 0;
  for (int r = 0; r < img.n_ranges; ++r)
    for (int bb = 120; bb < 136; ++bb)
      if (img.at(r, bb) > best) {
        best = img.at(r, bb);
        best_r = r;
      }
  EXPECT_NEAR(best_r * img.range_resolution, front, 0.03);
  EXPECT_GT(best, 0.8f);
  // More gain -> brighter.
  FireConfig hi = cfg;
  hi.gain_percent = 90;
  const SonarImage bright = src->Render(hi, 256, Timestamp(0));
  double s0 = 0, s1 = 0;
  for (size_t i = 0; i < img.intensity.size(); ++i) {
    s0 += img.intensity[i];
    s1 += bright.intensity[i];
  }
  EXPECT_GT(s1, s0 * 1.1);
}

TEST(FanImage, GeometryColoursAndCache) {
  SERDP_REQUIRE_SHARED("oculus/one_ping_8bit.raw");
  const SharedBytes buf = MakeShared(ReadAll(test::SharedDataDir() / "oculus/one_ping_8bit.raw"));
  const PingView v(buf);
  FanImageOptions o;
  o.width = 600;
  o.range_rings = 0;
  o.bearings = false;  // the raw fan
  FanImageRenderer r(o);
  const cv::Mat img = r.Render(v);
  EXPECT_EQ(img.cols, 600);
  EXPECT_EQ(img.type(), CV_8UC3);
  // 60 deg fan, 2 m: height = 2 m * scale + margins, scale = (600-48) / (2*2*sin 30).
  const double scale = 552.0 / (2 * 1.998 * 0.5);
  EXPECT_NEAR(img.rows, std::ceil(1.998 * scale) + 48, 2);
  // Outside the fan (bottom corners) is black, inside is coloured (inferno is never grey).
  EXPECT_EQ(img.at<cv::Vec3b>(img.rows - 5, 5), cv::Vec3b(0, 0, 0));
  const cv::Vec3b centre = img.at<cv::Vec3b>(img.rows / 2, img.cols / 2);
  EXPECT_GT(static_cast<int>(centre[0]) + centre[1] + centre[2], 0);
  // The pixel at beam 128 (bearing +0.11 deg), range bin 350 holds the sample value 237
  // mapped through inferno (bright yellow-orange: red channel high).
  const double rr = 350 * v.range_resolution() * scale;
  const cv::Point apex(300, img.rows - 24);
  const cv::Vec3b px = img.at<cv::Vec3b>(static_cast<int>(std::lround(apex.y - rr)), apex.x);
  EXPECT_GT(px[2], 200);
  EXPECT_EQ(r.map_builds(), 1);
  r.Render(v);
  EXPECT_EQ(r.map_builds(), 1);  // cached
  const auto dir = test::TempDir("fan");
  r.WritePng(v, dir / "fan.png");
  const cv::Mat back = cv::imread((dir / "fan.png").string());
  EXPECT_EQ(back.rows, img.rows);
  EXPECT_EQ(cv::norm(back, img, cv::NORM_INF), 0);
  EXPECT_THROW(r.WritePng(v, dir / "missing" / "x.png"), IoError);
  FanImageOptions bad;
  bad.width = 10;
  EXPECT_THROW(FanImageRenderer{bad}, InvalidArgument);
}

// Grey (the overlay's colour), which the inferno map never is.
bool Grey(const cv::Vec3b& p) { return p[0] > 120 && std::abs(p[0] - p[1]) < 16 && std::abs(p[1] - p[2]) < 16; }

TEST(FanImage, OverlayRingsInMetresAndBearingLines) {
  SERDP_REQUIRE_SHARED("oculus/one_ping_8bit.raw");
  const SharedBytes buf = MakeShared(ReadAll(test::SharedDataDir() / "oculus/one_ping_8bit.raw"));
  const PingView v(buf);
  FanImageOptions o;
  o.width = 600;
  const cv::Mat img = FanImageRenderer(o).Render(v);
  o.range_rings = 0;
  o.bearings = false;
  const cv::Mat raw = FanImageRenderer(o).Render(v);
  ASSERT_EQ(img.size(), raw.size());
  const double scale = 552.0 / (2 * 1.998 * 0.5);
  const cv::Point2d apex(300, img.rows - 24);
  auto at = [&](double r_m, double deg) {
    const double t = deg * M_PI / 180;
    return cv::Point(static_cast<int>(std::lround(apex.x + r_m * scale * std::sin(t))),
                     static_cast<int>(std::lround(apex.y - r_m * scale * std::cos(t))));
  };
  // 2 m fan, about 4 rings: at 0.5 m steps; the 1.0 m ring at -7 deg (between bearing lines).
  // An anti-aliased 1 px ring blends with the data: look for a strong change within 2 px.
  double ring = 0;
  for (int d = -2; d <= 2; ++d) {
    const cv::Point q = at(1.0, -7.0) + cv::Point(0, d);
    ring = std::max(ring, cv::norm(cv::Vec3d(img.at<cv::Vec3b>(q)) - cv::Vec3d(raw.at<cv::Vec3b>(q)), cv::NORM_L1));
  }
  EXPECT_GT(ring, 150);
  // Bearing lines every 15 deg: the 0 deg line at 0.8 m, not at 0.8 m and -7 deg.
  EXPECT_TRUE(Grey(img.at<cv::Vec3b>(at(0.8, 0.0))));
  EXPECT_FALSE(Grey(img.at<cv::Vec3b>(at(0.8, -7.0))));
  // Labels: light text pixels near the starboard edge of the 1.5 m ring, absent from the raw fan.
  const cv::Point lab = at(1.5, 30.0);
  const cv::Rect box(lab.x - 60, lab.y - 14, 56, 12);
  int light = 0, light_raw = 0;
  for (int y = box.y; y < box.y + box.height; ++y)
    for (int x = box.x; x < box.x + box.width; ++x) {
      light += Grey(img.at<cv::Vec3b>(y, x)) && img.at<cv::Vec3b>(y, x)[0] > 200;
      light_raw += Grey(raw.at<cv::Vec3b>(y, x)) && raw.at<cv::Vec3b>(y, x)[0] > 200;
    }
  EXPECT_GT(light, 20);
  EXPECT_EQ(light_raw, 0);
  // Elsewhere the overlay leaves the data alone.
  const cv::Point clear = at(1.25, -22.0);
  EXPECT_EQ(img.at<cv::Vec3b>(clear), raw.at<cv::Vec3b>(clear));
}

// In-suite fuzzing: the libFuzzer entry point over random bytes and mutations of valid
// pings, status datagrams and .oculus items. Any out-of-bounds read trips ASan builds.
TEST(Fuzz, EntryPointSurvivesRandomAndMutatedInputs) {
  std::mt19937_64 rng(2024);
  std::vector<Bytes> seeds = SomePings(3);
  seeds.push_back(EncodeStatus(StatusMessage{}));
  seeds.push_back(FireConfig{}.Encode());
  {
    const auto dir = test::TempDir("fuzz_seed");
    OculusLogWriter w(dir / "s.oculus", 0, true);
    w.Write(seeds[0], 0);
    w.Close();
    seeds.push_back(ReadAll(dir / "s.oculus"));
  }
  for (int i = 0; i < 300; ++i) {
    Bytes in;
    if (i % 5 == 0) {
      in.resize(rng() % 4096);
      for (auto& b : in) b = static_cast<uint8_t>(rng());
    } else {
      in = seeds[rng() % seeds.size()];
      const int flips = 1 + static_cast<int>(rng() % 8);
      for (int k = 0; k < flips && !in.empty(); ++k) {
        const size_t at = rng() % std::min<size_t>(in.size(), 300);  // headers live up front
        in[at] = static_cast<uint8_t>(rng());
      }
      if (rng() % 3 == 0) in.resize(rng() % (in.size() + 1));
    }
    EXPECT_EQ(FuzzOneInput(in.data(), in.size()), 0);
  }
}

}  // namespace
}  // namespace serdp::oculus
