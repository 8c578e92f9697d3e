// Reliability rules of docs/cli.md ("Outputs, signals, numbers"): SIGINT/SIGTERM finalize and
// exit 130, no silent overwrite (--force) and never over an input, NaN/inf and resource limits
// refused with a clear line, -q everywhere, failed stdout writes are failures.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>
#include <vector>

#include "cli.h"
#include "core/sonar_geometry.h"
#include "core/trajectory.h"
#include "test_util.h"
#include "videoencoder/writer.h"

namespace serdp::test::cli {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

size_t CountFiles(const fs::path& dir) {
  if (!fs::is_directory(dir)) return 0;
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.is_regular_file() ? 1 : 0;
  return n;
}

// A tool started in the background (stdout/stderr into scratch), to be signalled.
class Background {
 public:
  Background(const fs::path& scratch, const std::string& tool, const std::string& args)
      : err_(scratch / (tool + ".bg.err")) {
    const std::string cmd = "exec " + (ToolDir() / tool).string() + " " + args + " </dev/null >" +
                            (scratch / (tool + ".bg.out")).string() + " 2>" + err_.string();
    pid_ = fork();
    if (pid_ == 0) {
      execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
  }
  ~Background() {
    if (pid_ > 0 && !waited_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  // Waits (up to 60 s, polling) for `path` to exist while the tool runs; false if it ended first.
  bool WaitFor(const fs::path& path) {
    for (int i = 0; i < 12000; ++i) {
      if (fs::exists(path)) return true;
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        waited_ = true;
        code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        return false;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return false;
  }
  void Send(int sig) {
    if (!waited_) kill(pid_, sig);
  }
  // The exit code (128 + signal when killed by one).
  int Wait() {
    if (waited_) return code_;
    int status = 0;
    waitpid(pid_, &status, 0);
    waited_ = true;
    return code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  int Signal(int sig) {
    Send(sig);
    return Wait();
  }
  std::string err() const { return Slurp(err_); }

 private:
  fs::path err_;
  pid_t pid_ = -1;
  bool waited_ = false;
  int code_ = -1;
};

// A slow data set for the paced runs: 20 stereo frames at 1 fps (20 s at --realtime), 160x120.
const fs::path& SlowDataset() {
  static const fs::path dir = [] {
    const fs::path d = TempDir("reliability_slow_dataset");
    const int rc =
        RunCommand((ToolDir() / "serdp_sim").string() +
                   " --frames 20 --fps 1 --size 160x120 --sonar-rate 2 --beams 256 --no-ply -q -o " + d.string());
    EXPECT_EQ(rc, 0) << "serdp_sim could not write the slow data set";
    return d;
  }();
  return dir;
}

// One ProRes track of `n` frames 1 s apart: --play paces it for n seconds.
fs::path SlowMov(const fs::path& path, int n) {
  videoencoder::WriterOptions wo;
  wo.video = {{"left", 64, 48, 1, ""}};
  wo.sonar = false;
  videoencoder::MovWriter w(path, wo);
  for (int i = 0; i < n; ++i)
    w.AddVideoFrame(0, Timestamp(1'000'000'000LL * (i + 1)), cv::Mat(48, 64, CV_8UC3, cv::Scalar(10 * i)));
  w.Close();
  return path;
}

// --- SIGINT / SIGTERM: outputs finalized, "interrupted": true, exit 130 ----------------------

TEST(Signals, LsdSlamCliFinalizesOnSigint) {
  const fs::path d = TempDir(), out = d / "slam";
  Background bg(d, "lsd_slam_cli", (SlowDataset() / "mav0").string() + " --realtime -q -o " + out.string());
  ASSERT_TRUE(bg.WaitFor(out / "stereo_options.yaml")) << bg.err();
  EXPECT_EQ(bg.Signal(SIGINT), 130) << bg.err();
  const std::string stats = Slurp(out / "stats.json");
  EXPECT_NE(stats.find("\"interrupted\": true"), std::string::npos) << stats;
  EXPECT_TRUE(fs::exists(out / "trajectory.tum"));
  EXPECT_TRUE(fs::exists(out / "keyframes.tum"));
  EXPECT_TRUE(fs::exists(out / "cloud.ply"));
  // Stopped well before the 20 frames of the sequence were read.
  const size_t at = stats.find("\"frames\": ");
  ASSERT_NE(at, std::string::npos) << stats;
  EXPECT_LT(std::stoi(stats.substr(at + 10)), 20) << stats;
}

TEST(Signals, SerdpFuseFinalizesOnSigterm) {
  const fs::path d = TempDir(), out = d / "fused", scene = d / "scene.ply";
  // The true surface comes through a FIFO: serdp_fuse blocks reading it, so the signal surely
  // arrives before the first stage (no race with a fast run).
  ASSERT_EQ(mkfifo(scene.c_str(), 0600), 0);
  Background bg(d, "serdp_fuse", SlowDataset().string() + " -q --scene " + scene.string() + " -o " + out.string());
  ASSERT_TRUE(bg.WaitFor(out / "options.yaml")) << bg.err();
  bg.Send(SIGTERM);
  int fd = -1;
  for (int i = 0; i < 6000 && fd < 0; ++i) {  // the reader is there (or the tool ended): up to 30 s
    fd = open(scene.c_str(), O_WRONLY | O_NONBLOCK);
    if (fd < 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_GE(fd, 0) << "serdp_fuse never opened --scene: " << bg.err();
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 "
      "0\n";
  ASSERT_EQ(write(fd, ply.data(), ply.size()), static_cast<ssize_t>(ply.size()));
  close(fd);
  EXPECT_EQ(bg.Wait(), 130) << bg.err();
  const std::string stats = Slurp(out / "stats.json");
  EXPECT_NE(stats.find("\"interrupted\": true"), std::string::npos) << stats;
  EXPECT_NE(stats.find("\"interrupted_in\": \"slam\""), std::string::npos) << stats;
  EXPECT_NE(stats.find("\"bounds\": null"), std::string::npos) << stats;
  EXPECT_TRUE(fs::exists(out / "occupied.ply"));
  EXPECT_TRUE(fs::exists(out / "mesh.ply"));
  EXPECT_NE(bg.err().find("SIGTERM received"), std::string::npos) << bg.err();
}

TEST(Signals, SerdpPlayerExtractFinalizesOnSigint) {
  const fs::path d = TempDir(), x = d / "x", e = d / "euroc";
  const std::string mov = SlowMov(d / "slow.mov", 30).string();
  Background bg(d, "serdp_player", mov + " --play -q --extract " + x.string() + " --euroc " + e.string());
  ASSERT_TRUE(bg.WaitFor(x / "index.csv")) << bg.err();
  // At least one frame out (the first is due at once), then stop.
  ASSERT_TRUE(bg.WaitFor(x / "left" / "000000.png")) << bg.err();
  EXPECT_EQ(bg.Signal(SIGINT), 130) << bg.err();
  const auto rows = ReadCsv(x / "index.csv");  // header + one row per frame written
  ASSERT_GE(rows.size(), 2u);
  EXPECT_LT(rows.size(), 31u);
  EXPECT_EQ(rows.size() - 1, CountFiles(x / "left"));
  const auto euroc = ReadCsv(e / "mav0" / "cam0" / "data.csv");
  EXPECT_EQ(euroc.size(), CountFiles(e / "mav0" / "cam0" / "data"));
  EXPECT_TRUE(fs::exists(x / "options.yaml"));
}

// --- overwriting -----------------------------------------------------------------------------

TEST(Overwrite, StereoNeverOverwritesItsInputAndNeedsForce) {
  const fs::path d = TempDir();
  cv::Mat img(48, 96, CV_8UC1);
  cv::randu(img, 0, 255);
  const fs::path l = d / "L.png", r = d / "R.png";
  cv::imwrite(l.string(), img);
  cv::imwrite(r.string(), img);
  const std::string before = Slurp(l), pair = l.string() + " " + r.string() + " --max-disp 16";
  EXPECT_TRUE(IsError(Exec(d, "serdp_stereo", pair + " -o " + l.string()), "serdp_stereo", 2));
  EXPECT_TRUE(IsError(Exec(d, "serdp_stereo", pair + " --force -o " + l.string()), "serdp_stereo", 2));
  EXPECT_EQ(Slurp(l), before) << "the input was overwritten";
  const fs::path out = d / "d.pfm";
  EXPECT_EQ(Exec(d, "serdp_stereo", pair + " -q -o " + out.string()).code, 0);
  const Result again = Exec(d, "serdp_stereo", pair + " -o " + out.string());
  EXPECT_TRUE(IsError(again, "serdp_stereo", 73));
  EXPECT_NE(again.err.find("--force"), std::string::npos) << again.err;
  EXPECT_EQ(Exec(d, "serdp_stereo", pair + " --force -o " + out.string()).code, 0);
}

TEST(Overwrite, RecorderKeepsAnEarlierRecordingAndItsSideFiles) {
  const fs::path d = TempDir(), mov = d / "r.mov";
  const std::string images = (TinySimDataset() / "mav0" / "cam0" / "data").string();
  const std::string rec = "-q --camera folder:" + images + " --fast --frames 2 -o " + mov.string();
  ASSERT_EQ(Exec(d, "serdp_recorder", rec).code, 0);
  const auto size = fs::file_size(mov);
  EXPECT_TRUE(IsError(Exec(d, "serdp_recorder", rec), "serdp_recorder", 73));
  EXPECT_EQ(fs::file_size(mov), size);
  // A side file alone is an earlier recording's too.
  const fs::path mov2 = d / "s.mov";
  std::ofstream(d / "s.calibration.yaml") << "%YAML:1.0\n";
  EXPECT_TRUE(
      IsError(Exec(d, "serdp_recorder", "-q --camera folder:" + images + " --fast --frames 2 -o " + mov2.string()),
              "serdp_recorder", 73));
  EXPECT_FALSE(fs::exists(mov2));
  EXPECT_EQ(Exec(d, "serdp_recorder", rec + " --force").code, 0);
}

TEST(Overwrite, PlayerEurocIntoAnExistingDataSetNeedsForce) {
  const fs::path d = TempDir(), e = d / "euroc";
  const std::string mov = SlowMov(d / "m.mov", 3).string();
  ASSERT_EQ(Exec(d, "serdp_player", mov + " -q --euroc " + e.string()).code, 0);
  const std::string csv = Slurp(e / "mav0" / "cam0" / "data.csv");
  EXPECT_TRUE(IsError(Exec(d, "serdp_player", mov + " -q --to 1.5 --euroc " + e.string()), "serdp_player", 73));
  EXPECT_EQ(Slurp(e / "mav0" / "cam0" / "data.csv"), csv);
  EXPECT_TRUE(IsError(Exec(d, "serdp_player", mov + " -q --extract " + d.string()), "serdp_player", 2));  // holds m.mov
  EXPECT_EQ(Exec(d, "serdp_player", mov + " -q --force --to 1.5 --euroc " + e.string()).code, 0);
  EXPECT_EQ(ReadCsv(e / "mav0" / "cam0" / "data.csv").size(), 2u);  // the frames at 0 s and 1 s, nothing stale
}

TEST(Overwrite, SimForceLeavesNoStaleFrames) {
  const fs::path d = TempDir(), o = d / "ds";
  const std::string sim = " --fps 10 --size 64x48 --sonar-rate 0 --no-ply --no-depth -q -o " + o.string();
  ASSERT_EQ(Exec(d, "serdp_sim", "--frames 5" + sim).code, 0);
  ASSERT_EQ(CountFiles(o / "mav0" / "cam0" / "data"), 5u);
  EXPECT_TRUE(IsError(Exec(d, "serdp_sim", "--frames 2" + sim), "serdp_sim", 73));
  EXPECT_EQ(CountFiles(o / "mav0" / "cam0" / "data"), 5u);
  ASSERT_EQ(Exec(d, "serdp_sim", "--frames 2 --force" + sim).code, 0);
  EXPECT_EQ(CountFiles(o / "mav0" / "cam0" / "data"), 2u);
  EXPECT_EQ(CountFiles(o / "mav0" / "cam1" / "data"), 2u);
}

TEST(Overwrite, FolderOutputsOfSlamFuseEvalCalib) {
  const fs::path d = TempDir(), busy = d / "busy";
  fs::create_directories(busy);
  std::ofstream(busy / "keep.txt") << "mine\n";
  const fs::path& ds = TinySimDataset();
  EXPECT_TRUE(IsError(Exec(d, "lsd_slam_cli", ds.string() + " -q -o " + busy.string()), "lsd_slam_cli", 73));
  EXPECT_TRUE(IsError(Exec(d, "serdp_fuse", ds.string() + " -q -o " + busy.string()), "serdp_fuse", 73));
  const std::string gt = (ds / "groundtruth.tum").string();
  EXPECT_TRUE(IsError(Exec(d, "serdp_eval", "ate " + gt + " " + gt + " --plot " + busy.string()), "serdp_eval", 73));
  EXPECT_TRUE(
      IsError(Exec(d, "serdp_calib",
                   "project " + ds.string() + " --calib " + (ds / "calibration.yaml").string() + " --extrinsic " +
                       (ds / "sonar_extrinsic.yaml").string() + " --frame 0 -o " + (busy / "keep.txt").string()),
              "serdp_calib", 73));
  EXPECT_EQ(Slurp(busy / "keep.txt"), "mine\n");
}

// --- numbers ---------------------------------------------------------------------------------

TEST(Numbers, NanInfAndResourceLimitsAreRefused) {
  const fs::path d = TempDir();
  const fs::path& ds = TinySimDataset();
  const std::string fuse = ds.string() + " --no-vision --poses " + (ds / "groundtruth.tum").string() + " -q -o ";
  EXPECT_TRUE(IsError(Exec(d, "serdp_fuse", fuse + (d / "a").string() + " --bounds 0,0,0,nan,1,1"), "serdp_fuse", 2));
  EXPECT_TRUE(IsError(Exec(d, "serdp_fuse", fuse + (d / "b").string() + " --voxel nan"), "serdp_fuse", 2));
  EXPECT_TRUE(IsError(Exec(d, "serdp_fuse", fuse + (d / "c").string() + " --max-pose-gap inf"), "serdp_fuse", 2));
  // A NaN extrinsic is malformed data, not an empty model with exit 0.
  SonarExtrinsic e = ReadSonarExtrinsic(ds / "sonar_extrinsic.yaml");
  std::string text = Slurp(ds / "sonar_extrinsic.yaml");
  const fs::path nan_ext = d / "nan_extrinsic.yaml";
  {
    // Replace the first number of t's data with .nan (OpenCV YAML's NaN).
    const size_t t = text.find("t:");
    const size_t data = text.find("data:", t);
    const size_t open = text.find('[', data);
    const size_t comma = text.find_first_of(",]", open);
    ASSERT_NE(comma, std::string::npos) << text;
    text = text.substr(0, open + 1) + " .nan" + text.substr(comma);
    std::ofstream(nan_ext) << text;
  }
  EXPECT_TRUE(e.t.allFinite());
  EXPECT_TRUE(
      IsError(Exec(d, "serdp_fuse", fuse + (d / "e").string() + " --extrinsic " + nan_ext.string()), "serdp_fuse", 65));
  // 1 mm voxels over 64 m^3: refused before allocating, naming the limit.
  const Result big = Exec(d, "serdp_fuse", fuse + (d / "f").string() + " --voxel 0.001 --bounds -2,-2,-2,2,2,2");
  EXPECT_TRUE(IsError(big, "serdp_fuse", 2));
  EXPECT_NE(big.err.find("--max-memory-mb"), std::string::npos) << big.err;
  EXPECT_FALSE(fs::exists(d / "f" / "occupied.ply"));

  // serdp_stereo: a pair narrower than --max-disp with SGBM (OpenCV aborted: exit 134).
  cv::Mat img(94, 112, CV_8UC1);
  cv::randu(img, 0, 255);
  cv::imwrite((d / "l.png").string(), img);
  cv::imwrite((d / "r.png").string(), img);
  const std::string pair = (d / "l.png").string() + " " + (d / "r.png").string();
  const Result narrow = Exec(d, "serdp_stereo", pair + " --method sgbm --max-disp 128 -o " + (d / "n.pfm").string());
  EXPECT_TRUE(IsError(narrow, "serdp_stereo", 2));
  EXPECT_NE(narrow.err.find("max_disparity <= 96"), std::string::npos) << narrow.err;
  EXPECT_EQ(narrow.err.find("OpenCV("), std::string::npos) << narrow.err;
  EXPECT_EQ(Exec(d, "serdp_stereo", pair + " --method sgbm --max-disp 64 -o " + (d / "ok.pfm").string()).code, 0);
  const Result mem = Exec(d, "serdp_stereo", pair + " --max-disp 16 --max-memory-mb 0.1 -o " + (d / "m.pfm").string());
  EXPECT_TRUE(IsError(mem, "serdp_stereo", 2));
  EXPECT_NE(mem.err.find("--max-memory-mb"), std::string::npos) << mem.err;
  EXPECT_TRUE(
      IsError(Exec(d, "serdp_stereo", pair + " --gt-scale nan -o " + (d / "g.pfm").string()), "serdp_stereo", 2));

  // lsd_slam_cli: --fps 0 / NaN for image folders.
  const std::string folders = "--left " + (ds / "mav0" / "cam0" / "data").string() + " --right " +
                              (ds / "mav0" / "cam1" / "data").string() + " --calib " +
                              (ds / "calibration.yaml").string() + " -q -o ";
  EXPECT_TRUE(IsError(Exec(d, "lsd_slam_cli", folders + (d / "s1").string() + " --fps 0"), "lsd_slam_cli", 2));
  EXPECT_TRUE(IsError(Exec(d, "lsd_slam_cli", folders + (d / "s2").string() + " --fps nan"), "lsd_slam_cli", 2));
  // serdp_calib --redetect -1.
  EXPECT_TRUE(IsError(Exec(d, "serdp_calib",
                           "sonar " + ds.string() + " --calib " + (ds / "calibration.yaml").string() +
                               " --redetect -1 -o " + (d / "x.yaml").string()),
                      "serdp_calib", 2));
}

// --- -q, --gt, stdout ------------------------------------------------------------------------

TEST(Quiet, EveryOwnedToolAcceptsQ) {
  const fs::path d = TempDir();
  const fs::path& ds = TinySimDataset();
  const std::string gt = (ds / "groundtruth.tum").string();
  EXPECT_EQ(Exec(d, "serdp_eval", "ate " + gt + " " + gt + " -q").code, 0);
  EXPECT_EQ(Exec(d, "bm_camctl", "-q --list").code, 0);
  // -q parses; the run then fails for its own documented reason.
  EXPECT_TRUE(IsError(Exec(d, "lsd_slam_cli", "-q /nonexistent/mav0 -o " + (d / "o").string()), "lsd_slam_cli", 66));
  EXPECT_TRUE(IsError(Exec(d, "serdp_fuse", "-q /nonexistent -o " + (d / "o").string()), "serdp_fuse", 66));
  EXPECT_TRUE(IsError(Exec(d, "serdp_sim", "-q --scene /nonexistent.yaml -o " + (d / "o").string()), "serdp_sim", 66));
  EXPECT_TRUE(IsError(Exec(d, "serdp_player", "-q /nonexistent.mov --info"), "serdp_player", 66));
  EXPECT_TRUE(
      IsError(Exec(d, "serdp_recorder", "-q --camera folder:/nonexistent --frames 1 -o " + (d / "r.mov").string()),
              "serdp_recorder", 66));
  EXPECT_TRUE(IsError(Exec(d, "serdp_stereo", "-q /nonexistent.png /nonexistent.png -o " + (d / "x.pfm").string()),
                      "serdp_stereo", 66));
  EXPECT_TRUE(IsError(Exec(d, "serdp_calib", "-q sonar /nonexistent --calib c.yaml -o " + (d / "e.yaml").string()),
                      "serdp_calib", 66));
}

TEST(GroundTruth, LsdSlamCliChecksGtBeforeTheRun) {
  const fs::path d = TempDir(), out = d / "o";
  EXPECT_TRUE(
      IsError(Exec(d, "lsd_slam_cli",
                   TinySimDataset().string() + " -q -o " + out.string() + " --gt " + (d / "missing.tum").string()),
              "lsd_slam_cli", 66));
  EXPECT_FALSE(fs::exists(out / "trajectory.tum")) << "the SLAM ran before --gt was checked";
}

TEST(Stdout, AFailedResultWriteIsNotSuccess) {
  const fs::path d = TempDir();
  const std::string gt = (TinySimDataset() / "groundtruth.tum").string();
  const int rc = RunCommand("( " + (ToolDir() / "serdp_eval").string() + " ate " + gt + " " + gt + " >/dev/full 2>" +
                            (d / "err").string() + " )");
  EXPECT_EQ(rc, 74) << Slurp(d / "err");
  EXPECT_NE(Slurp(d / "err").find("serdp_eval: error: writing the results to stdout failed"), std::string::npos)
      << Slurp(d / "err");
  EXPECT_EQ(RunCommand((ToolDir() / "bm_camctl").string() + " --list >/dev/full 2>/dev/null"), 74);
}

// --- bad frames ------------------------------------------------------------------------------

// The tiny sim set's three pairs copied to d/left and d/right (lsd_slam_cli --left/--right),
// with the left images in frame order.
struct CopiedPairs {
  fs::path d = TempDir(), out = d / "slam";
  std::vector<fs::path> left;
  CopiedPairs() {
    fs::copy(TinySimDataset() / "mav0" / "cam0" / "data", d / "left");
    fs::copy(TinySimDataset() / "mav0" / "cam1" / "data", d / "right");
    for (const auto& e : fs::directory_iterator(d / "left")) left.push_back(e.path());
    std::sort(left.begin(), left.end());
  }
  std::string Args(const std::string& more) const {
    return "--left " + (d / "left").string() + " --right " + (d / "right").string() + " --calib " +
           (TinySimDataset() / "calibration.yaml").string() + " --fps 10 -q " + more + "-o ";
  }
};

TEST(BadFrames, OneUnreadableImageIsSkippedAndCounted) {
  const CopiedPairs p;
  ASSERT_EQ(p.left.size(), 3u);
  RandomFile(p.left[1], 2000);  // one frame's left image: random bytes
  const Result res = Exec(p.d, "lsd_slam_cli", p.Args("") + p.out.string());
  EXPECT_EQ(res.code, 0) << res.err;
  const std::string stats = Slurp(p.out / "stats.json");
  EXPECT_NE(stats.find("\"frames_unreadable\": 1"), std::string::npos) << stats;
  EXPECT_NE(stats.find("\"frames_processed\": 2"), std::string::npos) << stats;
  // Two of three unreadable: too little is left, and the error says how much.
  RandomFile(p.left[2], 2000);
  const Result most = Exec(p.d, "lsd_slam_cli", p.Args("") + (p.d / "slam2").string());
  EXPECT_EQ(most.code, 65) << most.err;  // after one warning per skipped frame
  EXPECT_NE(most.err.find("2 of 3 frames could not be read"), std::string::npos) << most.err;
}

// --max-frames N: the read-ahead stops at N pairs, so a bad pair after them is never read and
// the counts at the end are those of the pairs used.
TEST(BadFrames, MaxFramesReadsNoPairBeyondN) {
  const CopiedPairs p;
  ASSERT_EQ(p.left.size(), 3u);
  RandomFile(p.left[2], 2000);  // the third pair is unreadable
  const Result res = Exec(p.d, "lsd_slam_cli", p.Args("--max-frames 2 ") + p.out.string());
  EXPECT_EQ(res.code, 0) << res.err;
  const std::string stats = Slurp(p.out / "stats.json");
  EXPECT_NE(stats.find("\"frames_processed\": 2"), std::string::npos) << stats;
  EXPECT_NE(stats.find("\"frames_unreadable\": 0"), std::string::npos) << stats;  // was 1: read ahead
  EXPECT_EQ(res.err.find("could not"), std::string::npos) << res.err;
}

}  // namespace
}  // namespace serdp::test::cli
