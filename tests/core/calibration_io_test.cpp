// Calibration file formats in core: target.yaml, stereo YAML given as text (the .mov tag).
#include "core/calibration_io.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "core/error.h"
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

}  // namespace
}  // namespace serdp
