// serdp_recorder --camera FILE.mcap / FILE.bag: a ROS recording as the camera source. The new
// .mov holds every pair of the recording, at its recorded offsets, and its pixels (through
// ProRes, so to its precision, not bit for bit).
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <fstream>
#include <variant>

#include "input/input.h"
#include "ros_test_util.h"
#include "sim/dataset.h"
#include "test_util.h"
#include "test_util_sim.h"

namespace serdp::ros {
namespace {
namespace fs = std::filesystem;

struct Frames {
  std::vector<int64_t> t, t_right;
  cv::Mat first_left, first_right;
};

Frames ReadFrames(const fs::path& path) {
  Frames f;
  auto in = input::Open(path);
  while (auto s = in->Next()) {
    const auto* fr = std::get_if<input::Frame>(&*s);
    if (!fr) continue;
    if (f.t.empty()) {
      f.first_left = fr->left.clone();
      f.first_right = fr->right.clone();
    }
    f.t.push_back(fr->t.ns);
    f.t_right.push_back(fr->t_right.ns);
  }
  return f;
}

// serdp_recorder --camera SPEC --stereo --fast -o OUT; its exit code.
int Record(const std::string& spec, const fs::path& out, std::string* log) {
  return test::RunCommand((test::ToolDir() / "serdp_recorder").string() + " --camera '" + spec +
                              "' --stereo --fast -q --sonar none -o '" + out.string() + "' 2>&1",
                          log);
}

// The recorded frames against the source's: count, offsets from the first (the .mov's 90 kHz
// ticks: within 12 us), first pair's pixels (ProRes: PSNR).
void Compare(const Frames& src, const Frames& rec, const char* what) {
  ASSERT_EQ(rec.t.size(), src.t.size()) << what << ": every pair";
  for (size_t i = 0; i < src.t.size(); ++i) {
    EXPECT_NEAR(static_cast<double>(rec.t[i] - rec.t[0]), static_cast<double>(src.t[i] - src.t[0]), 12e3)
        << what << " frame " << i;
    EXPECT_NEAR(static_cast<double>(rec.t_right[i] - rec.t[0]), static_cast<double>(src.t_right[i] - src.t[0]), 12e3)
        << what << " right frame " << i;
  }
  for (const auto& [a, b] : {std::pair{src.first_left, rec.first_left}, std::pair{src.first_right, rec.first_right}}) {
    ASSERT_EQ(a.size(), b.size()) << what;
    cv::Mat ga = a, gb = b;
    ASSERT_EQ(ga.channels(), gb.channels()) << what;
    const double psnr = cv::PSNR(ga, gb);
    std::printf("%s: %zu pairs, first frame PSNR %.1f dB after ProRes\n", what, rec.t.size(), psnr);
    // Measured 45-46 dB (ProRes standard, the default profile); a wrong or shifted frame is < 20.
    EXPECT_GT(psnr, 38) << what;
  }
}

TEST(RecorderCamera, McapAsTheCamera) {
  const auto& mov = test::MakeSimMov("reccam_mov", 40);
  const fs::path dir = test::TempDir("reccam");
  const fs::path mcap = dir / "src.mcap", out = dir / "from_mcap.mov";
  std::string log;
  ASSERT_EQ(test::RunCommand((test::ToolDir() / "serdp_player").string() + " '" + mov.path.string() +
                                 "' --export-mcap '" + mcap.string() + "' -q 2>&1",
                             &log),
            0)
      << log;
  ASSERT_EQ(Record(mcap.string(), out, &log), 0) << log;
  const Frames src = ReadFrames(mcap), rec = ReadFrames(out);
  EXPECT_EQ(static_cast<int64_t>(src.t.size()), mov.frames);
  Compare(src, rec, "--camera .mcap");
  // video:FILE.mcap is the same source.
  ASSERT_EQ(Record("video:" + mcap.string(), dir / "video.mov", &log), 0) << log;
  EXPECT_EQ(ReadFrames(dir / "video.mov").t.size(), src.t.size());
}

TEST(RecorderCamera, BagAsTheCamera) {
  const fs::path data = test::SimDataset("reccam_bag_sim", [](sim::DatasetOptions& o) { o.frames = 30; });
  const fs::path dir = test::TempDir("reccam_bag");
  const fs::path bag = dir / "src.bag", out = dir / "from_bag.mov";
  std::string log;
  const std::string cmd = std::string("/usr/bin/python3 '") + SERDP_TEST_SOURCE_DIR + "/write_bag.py' '" +
                          data.string() + "' '" + bag.string() + "' --encoding bgr8 2>&1";
  ASSERT_EQ(test::RunCommand(cmd, &log), 0) << cmd << "\n" << log;
  ASSERT_EQ(Record(bag.string(), out, &log), 0) << log;
  const Frames src = ReadFrames(bag), rec = ReadFrames(out);
  EXPECT_EQ(src.t.size(), 30u);
  Compare(src, rec, "--camera .bag");
}

TEST(RecorderCamera, Errors) {
  const fs::path dir = test::TempDir("reccam_err");
  std::string log;
  EXPECT_EQ(Record((dir / "missing.mcap").string(), dir / "a.mov", &log), 66) << log;
  // Not an MCAP: malformed input.
  const fs::path junk = dir / "junk.mcap";
  { std::ofstream(junk) << "not an mcap file at all"; }
  EXPECT_NE(Record(junk.string(), dir / "b.mov", &log), 0) << log;
  EXPECT_FALSE(fs::exists(dir / "b.mov")) << "nothing written for an unreadable camera";
}

}  // namespace
}  // namespace serdp::ros
