// Calibration file formats in core: target.yaml, stereo YAML given as text (the .mov tag).
#include "core/calibration_io.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "core/camera.h"
#include "core/error.h"
#include "core/sonar_geometry.h"
#include "test_util.h"

namespace serdp {
namespace {
namespace fs = std::filesystem;

TEST(CalibrationIo, TargetDescription) {
  const fs::path d = test::TempDir("target_yaml");
  fs::create_directories(d);
  std::ofstream(d / "target.yaml") << "%YAML:1.0\ninner_corners_cols: 7\ninner_corners_rows: 5\nsquare_size: 0.04\n"
                                      "reflector_board: [0.01, 0.02, 0.0]\n";
  const TargetDescription t = ReadTargetDescription(d / "target.yaml");
  EXPECT_EQ(t.cols, 7);
  EXPECT_EQ(t.rows, 5);
  EXPECT_DOUBLE_EQ(t.square, 0.04);
  EXPECT_DOUBLE_EQ(t.reflector.y(), 0.02);
  std::ofstream(d / "bad.yaml") << "%YAML:1.0\ninner_corners_cols: 7\n";
  EXPECT_THROW(ReadTargetDescription(d / "bad.yaml"), FormatError);
  std::ofstream(d / "refl.yaml") << "%YAML:1.0\ninner_corners_cols: 7\ninner_corners_rows: 5\nsquare_size: 0.04\n"
                                    "reflector_board: [0.01, 0.02]\n";
  EXPECT_THROW(ReadTargetDescription(d / "refl.yaml"), FormatError);
  EXPECT_THROW(ReadTargetDescription(d / "missing.yaml"), IoError);
}

TEST(CalibrationIo, StereoCalibrationFromText) {
  StereoCalibration c;
  c.left.width = c.right.width = 64;
  c.left.height = c.right.height = 48;
  c.left.fx = c.left.fy = c.right.fx = c.right.fy = 50;
  c.left.cx = c.right.cx = 32;
  c.left.cy = c.right.cy = 24;
  c.T = Eigen::Vector3d(-0.07, 0, 0);
  const fs::path d = test::TempDir("calib_text");
  fs::create_directories(d);
  WriteStereoCalibration(d / "c.yaml", c);
  std::stringstream text;
  text << std::ifstream(d / "c.yaml").rdbuf();
  EXPECT_NEAR(ParseStereoCalibration(text.str(), "tag").Baseline(), 0.07, 1e-12);
  try {
    ParseStereoCalibration("%YAML:1.0\nK1: [1, 0, 0]\n", "the tag");
    FAIL() << "no error";
  } catch (const FormatError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("the tag: ", 0), 0u) << e.what();
  }
}

// Damaged files the fuzzer found (tests/fuzz/regressions/calibration): each reader answers
// with one FormatError naming the file. Before: cv::Exception / std::invalid_argument escaped
// (std::terminate in every tool), and a declared 16 GB matrix was allocated.
TEST(CalibrationIo, DamagedYamlIsAFormatErrorNamingTheFile) {
  const fs::path d = test::TempDir();
  const auto write = [&](const char* name, const std::string& text) {
    std::ofstream(d / name) << text;
    return d / name;
  };
  const auto map_r = write("map_r.yaml", "%YAML:1.0\nR:\n  a: 1\nt: [0, 0, 0]\n");
  const auto huge =
      write("huge.yaml",
            "%YAML:1.0\nR: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [1,0,0,0,1,0,0,0,1]\n"
            "t: !!opencv-matrix\n   rows: 2000000000\n   cols: 8\n   dt: d\n   data: [0, 0, 0]\n");
  const auto ros =
      write("ros.yaml", "image_width: abc\nimage_height: 480\ncamera_matrix:\n  data: [1,0,0,0,1,0,0,0,1]\n");
  for (const auto& p : {map_r, huge}) {
    try {
      (void)ReadSonarExtrinsic(p);
      ADD_FAILURE() << p << " was read";
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
    }
    EXPECT_THROW((void)ReadStereoCalibration(p), FormatError) << p;
  }
  try {
    (void)ReadRosCameraInfo(ros);
    ADD_FAILURE() << "read";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("'image_width' is not an integer"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace serdp
