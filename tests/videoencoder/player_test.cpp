// serdp_player end to end: --info JSON, --extract layout and contents, --sonar-png, --euroc,
// --from/--to/--every, exit codes.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <fstream>

#include "ve_test_util.h"
#include "videoencoder/writer.h"

namespace serdp::videoencoder {
namespace {
namespace fs = std::filesystem;

std::string Player() { return (test::ToolDir() / "serdp_player").string(); }

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

size_t CountFiles(const fs::path& d, const std::string& ext) {
  size_t n = 0;
  if (!fs::exists(d)) return 0;
  for (const auto& e : fs::directory_iterator(d)) n += e.path().extension() == ext;
  return n;
}

class PlayerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::TempDir();
    file_ = dir_ / "rec.mov";
    WriterOptions o;
    o.video = {{"left", 160, 120, 30, ""}, {"right", 160, 120, 30, ""}};
    o.start_time = Timestamp(0);
    std::shared_ptr<const std::vector<uint8_t>> real;
    if (const auto f = test::OptionalSharedFile("oculus/one_ping_8bit.raw"); !f.empty())
      real = testing::ReadFileBytes(f);
    MovWriter w(file_, o);
    for (int i = 0; i < 30; ++i) {
      const int64_t t = 10'000'000LL + i * 33'333'333LL;
      w.AddVideoFrame(0, Timestamp(t), testing::MakeFrame(i, 160, 120));
      w.AddVideoFrame(1, Timestamp(t + 100'000), testing::MakeFrame(i, 160, 120, 8, 2));
      if (i % 3 == 0) {
        auto p = (real && i % 2 == 0) ? real : testing::Blob(777 + static_cast<size_t>(i), i);
        if (p == real) ++n_real_;
        pings_ += std::string(p->begin(), p->end());
        ++n_pings_;
        w.AddSonar(Timestamp(t + 5'000'000), p);
      }
    }
  }
  fs::path dir_, file_;
  std::string pings_;
  int n_pings_ = 0;
  int n_real_ = 0;  // pings that are the real one (a fan image each); the rest are not pings
};

TEST_F(PlayerTest, InfoJson) {
  std::string out;
  ASSERT_EQ(test::RunCommand(Player() + " " + file_.string() + " --info -q", &out), 0) << out;
  EXPECT_NE(out.find("\"kind\": \"video\", \"role\": \"left\", \"codec\": \"prores\", \"codec_tag\": \"apcn\", "
                     "\"width\": 160, \"height\": 120"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("\"sample_count\": 30, \"first_pts_s\": 0.01,"), std::string::npos) << out;
  EXPECT_NE(out.find("\"codec_tag\": \"gpmd\""), std::string::npos);
  EXPECT_NE(out.find("\"sonar\": {\"pings\": " + std::to_string(n_pings_)), std::string::npos) << out;
  EXPECT_NE(out.find("\"frame_rate\": 30,"), std::string::npos) << out;
}

TEST_F(PlayerTest, ExtractWritesFramesPingsAndIndex) {
  const fs::path x = dir_ / "x";
  std::string out;
  ASSERT_EQ(test::RunCommand(Player() + " " + file_.string() + " --extract " + x.string() + " --sonar-png -q", &out), 0)
      << out;
  EXPECT_EQ(CountFiles(x / "left", ".png"), 30u);
  EXPECT_EQ(CountFiles(x / "right", ".png"), 30u);
  EXPECT_TRUE(fs::exists(x / "left" / "000000.png"));
  EXPECT_TRUE(fs::exists(x / "right" / "000029.png"));
  EXPECT_EQ(Slurp(x / "sonar" / "pings.raw"), pings_);  // byte-identical, back to back
  const auto rows = testing::Csv(Slurp(x / "index.csv"));
  ASSERT_EQ(rows.size(), 1u + 60u + static_cast<size_t>(n_pings_));
  EXPECT_EQ(rows[0], (std::vector<std::string>{"stream", "kind", "index", "pts_s", "file"}));
  int fans = 0;
  for (size_t i = 1; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i].size(), 5u);
    if (rows[i][1] == "video") {
      const int idx = std::stoi(rows[i][2]);
      const double expect = 0.01 + idx / 30.0 + (rows[i][0] == "right" ? 1e-4 : 0);
      EXPECT_NEAR(std::stod(rows[i][3]), expect, 1e-5);
      EXPECT_TRUE(fs::exists(x / rows[i][4])) << rows[i][4];
    } else if (rows[i][4].find(".png") != std::string::npos) {
      const cv::Mat fan = cv::imread((x / rows[i][4]).string());
      ASSERT_FALSE(fan.empty());
      EXPECT_EQ(fan.rows, 703);  // one pixel per range bin of the real ping
      EXPECT_GT(cv::mean(fan)[2], 5.0);
      ++fans;
    }
  }
  EXPECT_EQ(fans, n_real_);  // every real ping drew a fan, the blobs none
  // Extracted frames are the recorded ones.
  const cv::Mat f0 = cv::imread((x / "left" / "000000.png").string());
  EXPECT_GE(testing::Psnr(f0, testing::MakeFrame(0, 160, 120)), 40.0);
}

TEST_F(PlayerTest, RangeEveryTiffAndEuroc) {
  const fs::path x = dir_ / "r", e = dir_ / "euroc";
  std::string out;
  ASSERT_EQ(test::RunCommand(Player() + " " + file_.string() + " --extract " + x.string() +
                                 " --from 0.3 --to 0.7 --every 2 --format tiff16 --euroc " + e.string() + " -q",
                             &out),
            0)
      << out;
  // Frames 9..21 are in [0.3, 0.7] s (pts 0.01 + i/30); every 2nd by index: 10, 12, .., 20.
  EXPECT_EQ(CountFiles(x / "left", ".tiff"), 6u);
  const cv::Mat t = cv::imread((x / "left" / "000010.tiff").string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(t.empty());
  EXPECT_EQ(t.depth(), CV_16U);
  const auto csv = testing::Csv(Slurp(e / "mav0" / "cam1" / "data.csv"));
  ASSERT_EQ(csv.size(), 7u);
  EXPECT_EQ(csv[0][0], "#timestamp [ns]");
  EXPECT_NEAR(std::stod(csv[1][0]), 10'000'000.0 + 10 * 33'333'333.0 + 100'000, 1000.0);  // ns, 90 kHz ticks
  EXPECT_TRUE(fs::exists(e / "mav0" / "cam1" / "data" / csv[1][1]));
  EXPECT_EQ(CountFiles(e / "mav0" / "cam0" / "data", ".png"), 6u);
}

TEST_F(PlayerTest, ExitCodes) {
  std::string out;
  EXPECT_EQ(test::RunCommand(Player(), &out), 2);
  EXPECT_EQ(test::RunCommand(Player() + " " + file_.string(), &out), 2);  // nothing to do
  EXPECT_EQ(test::RunCommand(Player() + " " + file_.string() + " --extract x --every 0", &out), 2);
  EXPECT_EQ(test::RunCommand(Player() + " " + (dir_ / "missing.mov").string() + " --info", &out), 66);
  { std::ofstream(dir_ / "text.mov") << "not a movie at all, plain text\n"; }
  EXPECT_EQ(test::RunCommand(Player() + " " + (dir_ / "text.mov").string() + " --info", &out), 65);
  EXPECT_NE(out.find("not a QuickTime"), std::string::npos) << out;
  { std::ofstream(dir_ / "blocker") << "x"; }
  EXPECT_EQ(
      test::RunCommand(Player() + " " + file_.string() + " --extract " + (dir_ / "blocker" / "out").string(), &out),
      73);
}

}  // namespace
}  // namespace serdp::videoencoder
