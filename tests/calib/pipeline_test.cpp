// The whole calibration pipeline as a user runs it: serdp_sim --scene calib-target writes a
// data set, serdp_calib sonar recovers the extrinsic from it (and from a .mov recorded from
// the same frames and pings with the videoencoder writer), serdp_calib project puts the
// reflector back into the image.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <fstream>
#include <regex>
#include <sstream>

#include "calib/camera_sonar.h"
#include "calib/mov_sequence.h"
#include "calib/sim_dataset.h"
#include "core/camera.h"
#include "core/sonar_geometry.h"
#include "test_util.h"
#include "videoencoder/writer.h"

namespace serdp::calib {
namespace {
namespace fs = std::filesystem;

constexpr double kDeg = M_PI / 180.0;
constexpr int kFrames = 30;
// Measured on this data set (docs/calib.md): refined errors of both inputs stay below these.
constexpr double kMaxTranslationErrorM = 0.005;
constexpr double kMaxRotationErrorDeg = 0.5;

std::string Tools() { return serdp::test::ToolDir().string(); }

using serdp::test::ReadCsv;

class Pipeline : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(serdp::test::TempDir("calib_pipeline_data"));
    std::string out;
    const int rc = serdp::test::RunCommand(Tools() + "/serdp_sim --scene calib-target --frames " +
                                               std::to_string(kFrames) + " -q -o " + dir_->string() + " 2>&1",
                                           &out);
    ASSERT_EQ(rc, 0) << out;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static const fs::path& Dir() { return *dir_; }

  // Runs serdp_calib sonar and returns the written extrinsic's errors against the truth.
  static void Calibrate(const std::string& input, const std::string& extra, const fs::path& out_yaml, std::string* out,
                        double* dt, double* dr_deg) {
    const int rc = serdp::test::RunCommand(Tools() + "/serdp_calib sonar " + input + " --calib " +
                                               (Dir() / "calibration.yaml").string() + extra + " -o " +
                                               out_yaml.string() + " 2>/dev/null",
                                           out);
    ASSERT_EQ(rc, 0) << *out;
    const SonarExtrinsic truth = ReadSonarExtrinsic(Dir() / "sonar_extrinsic.yaml");
    const SonarExtrinsic e = ReadSonarExtrinsic(out_yaml);
    *dt = (e.t - truth.t).norm();
    *dr_deg = RotationAngle(e.R, truth.R) / kDeg;
    std::cout << input << ": |dt| " << *dt * 1e3 << " mm (" << (e.t - truth.t).transpose() * 1e3 << "), rotation "
              << *dr_deg << " deg\n";
  }

  static int Accepted(const std::string& out) {
    std::smatch m;
    static const std::regex re(R"(accepted observations: (\d+) of (\d+))");
    if (!std::regex_search(out, m, re)) return -1;
    return std::stoi(m[1]);
  }

  static fs::path* dir_;
};
fs::path* Pipeline::dir_ = nullptr;

TEST_F(Pipeline, SonarExtrinsicFromSimDataSet) {
  const fs::path tmp = serdp::test::TempDir();
  std::string out;
  double dt = 0, dr = 0, dt_lin = 0, dr_lin = 0;
  Calibrate(Dir().string(), "", tmp / "e.yaml", &out, &dt, &dr);
  EXPECT_GE(Accepted(out), 9) << out;
  EXPECT_LT(dt, kMaxTranslationErrorM) << out;
  EXPECT_LT(dr, kMaxRotationErrorDeg) << out;
  // Same format as the simulator's file: core's reader accepts it (done in Calibrate), and
  // the keys match.
  cv::FileStorage a((tmp / "e.yaml").string(), cv::FileStorage::READ),
      b((Dir() / "sonar_extrinsic.yaml").string(), cv::FileStorage::READ);
  for (const char* k : {"R", "t"}) {
    EXPECT_FALSE(a[k].empty()) << k;
    EXPECT_EQ(a[k].type(), b[k].type()) << k;
  }
  Calibrate(Dir().string(), " --linear-only", tmp / "lin.yaml", &out, &dt_lin, &dr_lin);
  EXPECT_LT(dt, dt_lin + 1e-4) << "refinement should not be worse than the linear solution";
}

TEST_F(Pipeline, ProjectPutsTheReflectorOnItsTruePixel) {
  const fs::path tmp = serdp::test::TempDir();
  std::string out;
  double dt = 0, dr = 0;
  Calibrate(Dir().string(), "", tmp / "e.yaml", &out, &dt, &dr);
  const StereoCalibration calib = ReadStereoCalibration(Dir() / "calibration.yaml");
  const SonarExtrinsic truth = ReadSonarExtrinsic(Dir() / "sonar_extrinsic.yaml");
  const auto refl = ReadCsv(Dir() / "sonar" / "reflector.csv");  // frame, t, range, bearing, elevation, ...
  ASSERT_EQ(refl.size(), static_cast<size_t>(kFrames));
  for (int frame : {1, kFrames / 2, kFrames - 2}) {
    // With the true extrinsic the error is the reflector detection and the projection alone
    // (bound 3 px, the issue's); with the calibrated one it adds the calibration's vertical
    // error (measured 3.0-4.5 px: t_y and pitch are the weak axes; docs/calib.md).
    for (const auto& [yaml, bound] : {std::pair{Dir() / "sonar_extrinsic.yaml", 3.0}, std::pair{tmp / "e.yaml", 5.0}}) {
      // Both extrinsics draw into the same overlay: --force (the second would be refused).
      const fs::path png = tmp / ("overlay" + std::to_string(frame) + ".png");
      const int rc = serdp::test::RunCommand(Tools() + "/serdp_calib project " + Dir().string() + " --calib " +
                                                 (Dir() / "calibration.yaml").string() + " --extrinsic " +
                                                 yaml.string() + " --frame " + std::to_string(frame) + " --force -o " +
                                                 png.string() + " 2>/dev/null",
                                             &out);
      ASSERT_EQ(rc, 0) << out;
      ASSERT_TRUE(fs::exists(png));
      EXPECT_FALSE(cv::imread(png.string()).empty());
      std::smatch m;
      static const std::regex re(R"(reflector: .* centre-line pixel \(([-0-9.]+), ([-0-9.]+)\))");
      ASSERT_TRUE(std::regex_search(out, m, re)) << out;
      const Eigen::Vector2d got(std::stod(m[1]), std::stod(m[2]));
      // The true image position of the reflector at the centre-line elevation.
      const auto& r = refl[static_cast<size_t>(frame)];
      const SonarPolar p{std::stod(r[2]), std::stod(r[3]), 0.0};
      const Eigen::Vector2d want = calib.left.Project(truth.ToCamera(SonarPolarToCartesian(p)));
      std::cout << "frame " << frame << " (" << yaml.filename() << "): reflector at " << got.transpose() << " px, true "
                << want.transpose() << " px, error " << (got - want).norm() << " px\n";
      EXPECT_LT((got - want).norm(), bound) << out;
    }
  }
}

// Records the data set's frames and pings into a .mov the way serdp_recorder does (left and
// right ProRes tracks, the raw Oculus messages on the sonar track), with the pings 3 ms after
// their frames, an extra ping 9 ms after every 8th frame and one ping 0.5 s after the end.
fs::path RecordMov(const fs::path& dir, const fs::path& mov, int* extra_near, int* extra_far) {
  const auto left = ReadCsv(dir / "mav0/cam0/data.csv");
  const auto right = ReadCsv(dir / "mav0/cam1/data.csv");
  const auto pings = ReadCsv(dir / "sonar/pings.csv");  // id, t, offset, size
  EXPECT_EQ(left.size(), right.size());
  std::ifstream raw(dir / "sonar/pings.raw", std::ios::binary);
  std::vector<std::shared_ptr<const std::vector<uint8_t>>> msgs;
  for (const auto& p : pings) {
    auto b = std::make_shared<std::vector<uint8_t>>(std::stoull(p[3]));
    raw.seekg(static_cast<std::streamoff>(std::stoull(p[2])));
    raw.read(reinterpret_cast<char*>(b->data()), static_cast<std::streamsize>(b->size()));
    msgs.push_back(b);
  }
  const cv::Mat first = cv::imread((dir / "mav0/cam0/data" / left[0][1]).string(), cv::IMREAD_COLOR);
  videoencoder::WriterOptions o;
  o.video = {{"left", first.cols, first.rows, 30.0, "serdp_sim"}, {"right", first.cols, first.rows, 30.0, "serdp_sim"}};
  const Timestamp t0(std::stoll(left[0][0]));
  ManualClock clock(t0);
  o.clock = &clock;
  o.start_time = t0;
  videoencoder::MovWriter w(mov, o);
  *extra_near = *extra_far = 0;
  for (size_t i = 0; i < left.size(); ++i) {
    const int64_t t = std::stoll(left[i][0]);
    EXPECT_TRUE(
        w.AddVideoFrame(0, Timestamp(t), cv::imread((dir / "mav0/cam0/data" / left[i][1]).string(), cv::IMREAD_COLOR)));
    EXPECT_TRUE(w.AddVideoFrame(1, Timestamp(t + 300'000),
                                cv::imread((dir / "mav0/cam1/data" / right[i][1]).string(), cv::IMREAD_COLOR)));
    EXPECT_EQ(std::stoll(pings[i][1]), t);  // the simulator renders the ping at the frame time
    EXPECT_TRUE(w.AddSonar(Timestamp(t + 3'000'000), msgs[i]));
    if (i % 8 == 2) {
      EXPECT_TRUE(w.AddSonar(Timestamp(t + 9'000'000), msgs[i]));
      ++*extra_near;
    }
  }
  EXPECT_TRUE(w.AddSonar(Timestamp(std::stoll(left.back()[0]) + 500'000'000), msgs.back()));
  ++*extra_far;
  const auto stats = w.Close();
  EXPECT_EQ(stats.sonar.total_dropped(), 0u);
  return mov;
}

TEST_F(Pipeline, MovRecordingGivesTheSameAccuracy) {
  const fs::path tmp = serdp::test::TempDir();
  int near = 0, far = 0;
  const fs::path mov = RecordMov(Dir(), tmp / "calib.mov", &near, &far);

  // Pairing: every frame gets its own ping (3 ms), the extra pings are reported.
  const MovSequence seq(mov);
  EXPECT_EQ(seq.num_frames(), kFrames);
  EXPECT_EQ(seq.pairing().pairs, kFrames);
  EXPECT_EQ(seq.pairing().too_far, far);
  EXPECT_EQ(seq.pairing().superseded, near);
  EXPECT_NEAR(seq.pairing().worst_pair_dt_ns, 3'000'000, 50'000);

  const TargetSpec target = ReadTargetYaml(Dir() / "target.yaml");
  const std::string board = " --board " + std::to_string(target.board.cols) + "x" + std::to_string(target.board.rows) +
                            " --square " + std::to_string(target.board.square);
  std::string out_mov, out_dir;
  double dt = 0, dr = 0, dt_dir = 0, dr_dir = 0;
  Calibrate(mov.string(), board, tmp / "e_mov.yaml", &out_mov, &dt, &dr);
  EXPECT_NE(out_mov.find("pairing: " + std::to_string(kFrames) + " left frames"), std::string::npos) << out_mov;
  EXPECT_GE(Accepted(out_mov), 9) << out_mov;
  EXPECT_LT(dt, kMaxTranslationErrorM) << out_mov;
  EXPECT_LT(dr, kMaxRotationErrorDeg) << out_mov;
  // ProRes-decoded frames give (nearly) the same board poses as the PNGs.
  Calibrate(Dir().string(), "", tmp / "e_dir.yaml", &out_dir, &dt_dir, &dr_dir);
  const SonarExtrinsic a = ReadSonarExtrinsic(tmp / "e_mov.yaml"), b = ReadSonarExtrinsic(tmp / "e_dir.yaml");
  EXPECT_LT((a.t - b.t).norm(), 0.002);
  EXPECT_LT(RotationAngle(a.R, b.R) / kDeg, 0.2);

  // project on the .mov
  std::string out;
  const fs::path png = tmp / "overlay.png";
  ASSERT_EQ(
      serdp::test::RunCommand(Tools() + "/serdp_calib project " + mov.string() + board + " --calib " +
                                  (Dir() / "calibration.yaml").string() + " --extrinsic " +
                                  (tmp / "e_mov.yaml").string() + " --frame 3 -o " + png.string() + " 2>/dev/null",
                              &out),
      0)
      << out;
  EXPECT_NE(out.find("reflector:"), std::string::npos) << out;
  EXPECT_FALSE(cv::imread(png.string()).empty());
}

// The .mov exported to MCAP (serdp_player --export-mcap, raw images, /sonar/raw): serdp_calib
// pairs and calibrates it exactly as the .mov (same pixels, pings and times), and project
// seeks to the same frame.
TEST_F(Pipeline, McapOfTheMovGivesTheSameExtrinsic) {
  const fs::path tmp = serdp::test::TempDir();
  int near = 0, far = 0;
  const fs::path mov = RecordMov(Dir(), tmp / "calib.mov", &near, &far), mcap = tmp / "calib.mcap";
  std::string out;
  ASSERT_EQ(serdp::test::RunCommand(
                Tools() + "/serdp_player " + mov.string() + " --export-mcap " + mcap.string() + " -q 2>&1", &out),
            0)
      << out;
  const MovSequence seq(mcap);
  EXPECT_EQ(seq.num_frames(), kFrames);
  EXPECT_EQ(seq.pairing().pairs, kFrames);
  EXPECT_EQ(seq.pairing().too_far, far);
  EXPECT_EQ(seq.pairing().superseded, near);
  const TargetSpec target = ReadTargetYaml(Dir() / "target.yaml");
  const std::string board = " --board " + std::to_string(target.board.cols) + "x" + std::to_string(target.board.rows) +
                            " --square " + std::to_string(target.board.square);
  std::string out_mov, out_mcap;
  double dt = 0, dr = 0, dt_mcap = 0, dr_mcap = 0;
  Calibrate(mov.string(), board, tmp / "e_mov.yaml", &out_mov, &dt, &dr);
  Calibrate(mcap.string(), board + " --sonar-topic /sonar/raw", tmp / "e_mcap.yaml", &out_mcap, &dt_mcap, &dr_mcap);
  EXPECT_EQ(Accepted(out_mcap), Accepted(out_mov)) << out_mcap;
  const SonarExtrinsic a = ReadSonarExtrinsic(tmp / "e_mov.yaml"), b = ReadSonarExtrinsic(tmp / "e_mcap.yaml");
  EXPECT_EQ(a.t, b.t);
  EXPECT_EQ(a.R, b.R);
  // project: frame 3 of the MCAP is frame 3 of the .mov (Seek keeps the file's frame numbers).
  std::string proj[2];
  for (int i = 0; i < 2; ++i) {
    const fs::path& in = i == 0 ? mov : mcap;
    ASSERT_EQ(serdp::test::RunCommand(Tools() + "/serdp_calib project " + in.string() + board + " --calib " +
                                          (Dir() / "calibration.yaml").string() + " --extrinsic " +
                                          (tmp / "e_mov.yaml").string() + " --frame 3 -o " +
                                          (tmp / ("p" + std::to_string(i) + ".png")).string() + " 2>/dev/null",
                                      &proj[i]),
              0)
        << proj[i];
  }
  const auto reflector = [](const std::string& s) { return s.substr(s.find("reflector:")); };
  ASSERT_NE(proj[1].find("reflector:"), std::string::npos) << proj[1];
  EXPECT_EQ(reflector(proj[0]), reflector(proj[1]));
}

TEST_F(Pipeline, MovWithoutTargetOrPingsIsAClearError) {
  const fs::path tmp = serdp::test::TempDir();
  int near = 0, far = 0;
  const fs::path mov = RecordMov(Dir(), tmp / "calib.mov", &near, &far);
  std::string out;
  // A .mov carries no target.yaml: --board/--square are needed.
  EXPECT_EQ(
      serdp::test::RunCommand(Tools() + "/serdp_calib sonar " + mov.string() + " --calib " +
                                  (Dir() / "calibration.yaml").string() + " -o " + (tmp / "e.yaml").string() + " 2>&1",
                              &out),
      65)
      << out;
  EXPECT_NE(out.find("--board"), std::string::npos) << out;
  // A tolerance below the 3 ms offset pairs nothing: the calibration says what is missing.
  EXPECT_EQ(serdp::test::RunCommand(
                Tools() + "/serdp_calib sonar " + mov.string() + " --board 9x6 --square 0.04 --max-pair-dt 1 --calib " +
                    (Dir() / "calibration.yaml").string() + " -o " + (tmp / "e.yaml").string() + " 2>&1",
                &out),
            65)
      << out;
  EXPECT_NE(out.find("0 pairs"), std::string::npos) << out;
  EXPECT_NE(out.find("at least 9"), std::string::npos) << out;
}

}  // namespace
}  // namespace serdp::calib
