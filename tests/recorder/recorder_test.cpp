// End-to-end tests of serdp_recorder: the real binary, the embedded simulated sensor head
// (cameras in process, Oculus simulator on loopback reached through the real client), the
// real MOV writer, checked by reading the files back with MovReader.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>

#include "core/camera.h"
#include "core/sonar_geometry.h"
#include "core/trajectory.h"
#include "recorder/read_back.h"
#include "test_util.h"
#include "videoencoder/reader.h"

namespace serdp {
namespace {

namespace fs = std::filesystem;
namespace ve = serdp::videoencoder;
using test::FileContents;
using test::ReadBack;

constexpr int64_t kPairTolNs = 1'000'000'000LL / 120;
// Under TSan the simulator renders 10-20x slower (often ~1 frame/s on a loaded 2-core box):
// rate-like minimums shrink to what still exercises the checks; the invariants stay exact.
#if defined(__SANITIZE_THREAD__)
constexpr bool kSlowBuild = true;
#else
constexpr bool kSlowBuild = false;
#endif

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Integer value of "key": N in a JSON text (first occurrence after the key `after`).
int64_t JsonInt(const std::string& json, const std::string& key, const std::string& after = "") {
  const size_t from = after.empty() ? 0 : json.find("\"" + after + "\"");
  if (from == std::string::npos) return -1;
  std::smatch m;
  const std::string tail = json.substr(from);
  if (!std::regex_search(tail, m, std::regex("\"" + key + "\": (-?[0-9]+)"))) return -1;
  return std::stoll(m[1]);
}
double JsonNum(const std::string& json, const std::string& key) {
  std::smatch m;
  if (!std::regex_search(json, m, std::regex("\"" + key + "\": (-?[0-9.eE+-]+)"))) return -1;
  return std::stod(m[1]);
}
std::string JsonStr(const std::string& json, const std::string& key) {
  std::smatch m;
  if (!std::regex_search(json, m, std::regex("\"" + key + "\": \"([^\"]*)\""))) return "";
  return m[1];
}
std::string DropsObject(const std::string& json) {
  std::smatch m;
  if (!std::regex_search(json, m, std::regex("\"drops\": \\{([^}]*)\\}"))) return "?";
  return m[1];
}
// Drops other than frames the simulator could not render in time (a CPU-load effect that is
// counted at the source, like a camera losing frames): the pipeline itself must drop none.
std::string PipelineDrops(const std::string& json) {
  return std::regex_replace(DropsObject(json), std::regex("\"source_render_late\": [0-9]+,? ?"), "");
}

struct Child {
  pid_t pid = -1;
  fs::path out, err;
};

// Starts the recorder with stdout/stderr to files; optional file-size limit (bytes).
Child Spawn(const std::vector<std::string>& args, const fs::path& dir, rlim_t fsize_limit = 0) {
  Child c;
  c.out = dir / "stdout.json";
  c.err = dir / "stderr.log";
  const std::string exe = (test::ToolDir() / "serdp_recorder").string();
  std::vector<std::string> argv_s = {exe};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  c.pid = fork();
  if (c.pid == 0) {
    if (!freopen(c.out.c_str(), "w", stdout) || !freopen(c.err.c_str(), "w", stderr)) _exit(127);
    if (fsize_limit > 0) {
      rlimit rl{fsize_limit, fsize_limit};
      setrlimit(RLIMIT_FSIZE, &rl);
    }
    std::vector<char*> argv;
    for (auto& s : argv_s) argv.push_back(s.data());
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return c;
}

int Wait(const Child& c) {
  int status = 0;
  waitpid(c.pid, &status, 0);
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

// Waits until the recorder logs that it started recording (start-up time depends on the
// machine's load), at most 60 s.
void WaitForRecordingStart(const Child& c) {
  for (int i = 0; i < 600; ++i) {
    if (Slurp(c.err).find("recording to ") != std::string::npos) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ADD_FAILURE() << "recorder did not start recording";
}

// Runs to completion.
int RunRecorder(const std::vector<std::string>& args, const fs::path& dir, std::string* json, rlim_t fsize_limit = 0) {
  Child c = Spawn(args, dir, fsize_limit);
  const int rc = Wait(c);
  *json = Slurp(c.out);
  if (rc != 0) std::cerr << "recorder exit " << rc << ", stderr:\n" << Slurp(c.err) << "\n";
  return rc;
}

class RecorderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // The test target depends on the tool: a missing one is a broken build, not a skip.
    ASSERT_TRUE(fs::exists(test::ToolDir() / "serdp_recorder")) << "serdp_recorder not built";
    dir_ = test::TempDir();
  }
  fs::path dir_;
};

TEST_F(RecorderTest, SimStereoWithSonarMatchesSummaryAndPairsWithin120thSecond) {
  const fs::path file = dir_ / "rec.mov";
  std::string json;
  ASSERT_EQ(
      RunRecorder({"--sim", "--stereo", "--sonar", "auto", "--duration", "4", "--size", "320x240", "-o", file.string()},
                  dir_, &json),
      0)
      << json;
  ASSERT_FALSE(json.empty());
  EXPECT_EQ(JsonStr(json, "stop_reason"), "duration");
  EXPECT_EQ(JsonStr(json, "file"), file.string());
  const int64_t left = JsonInt(json, "left", "frames"), right = JsonInt(json, "right", "frames");
  const int64_t pings = JsonInt(json, "pings");
  // 4 s at the simulator's 30 fps: 120 instants, each recorded or counted as not rendered in
  // time (on a loaded machine -- or under TSan -- the ray tracer is slower than real time; the
  // source also counts late instants outside the recording window, so only a lower bound on the
  // sum holds at any speed).
  const int64_t late = std::max<int64_t>(0, JsonInt(json, "source_render_late"));
  // (The source counts a skipped instant when it notices it, so up to a frame-render time at the
  // window's ends may be missed: 10% slack.)
  EXPECT_GE(left + late, 108) << json;
  EXPECT_LE(left, 121) << json;  // never more frames than instants in [0, 4 s)
  EXPECT_GE(left, kSlowBuild ? 1 : 10);
  EXPECT_EQ(left, right);
  EXPECT_EQ(left, JsonInt(json, "samples_captured"));
  EXPECT_GE(pings, kSlowBuild ? 1 : 4);  // the simulator pings at the normal rate (up to 10 Hz)
  // Every ping received is written, outside the recording window, or a counted writer drop.
  int64_t sonar_drops = 0;
  for (const char* r : {"queue_full", "before_start", "non_monotonic", "too_large", "closed", "encode_error"})
    sonar_drops += std::max<int64_t>(0, JsonInt(json, std::string("writer_sonar_") + r));
  EXPECT_EQ(JsonInt(json, "pings_received"), pings + JsonInt(json, "pings_not_recording") + sonar_drops) << json;
  EXPECT_EQ(PipelineDrops(json), "") << json;
  EXPECT_LE(JsonNum(json, "max_pair_skew_ms"), 1000.0 / 120.0);

  const FileContents fc = ReadBack(file);
  EXPECT_FALSE(fc.fragmented) << "a finished recording is rewritten with a full index";
  ASSERT_EQ(fc.video.size(), 2u);
  EXPECT_EQ(fc.roles[0], "left");
  EXPECT_EQ(fc.roles[1], "right");
  EXPECT_EQ(fc.codecs[0], "apcn");  // ProRes 422 standard
  EXPECT_EQ(fc.codecs[1], "apcn");
  EXPECT_EQ(static_cast<int64_t>(fc.video[0].size()), left);
  EXPECT_EQ(static_cast<int64_t>(fc.video[1].size()), right);
  EXPECT_EQ(fc.pings, pings);
  EXPECT_EQ(fc.valid_pings, pings);
  for (size_t i = 0; i < fc.video[0].size() && i < fc.video[1].size(); ++i)
    ASSERT_LE(std::abs(fc.video[0][i] - fc.video[1][i]), kPairTolNs) << "pair " << i;
  // Frames 1/30 s apart on the shared clock; pings spread over the same span.
  // Frame times are whole simulator periods (1/30 s) apart on the shared clock.
  ASSERT_GE(fc.video[0].size(), kSlowBuild ? 1u : 2u);
  for (size_t i = 1; i < fc.video[0].size(); ++i) {
    const double periods = static_cast<double>(fc.video[0][i] - fc.video[0][i - 1]) / (1e9 / 30);
    ASSERT_GE(periods, 0.97) << "frame " << i;
    ASSERT_NEAR(periods, std::round(periods), 0.03) << "frame " << i;
  }
  ASSERT_FALSE(fc.ping_times.empty());
  EXPECT_GE(fc.ping_times.front().seconds(), 0.0);
  if (!kSlowBuild) {
    EXPECT_LT(fc.ping_times.front().seconds(), 1.5);
    EXPECT_GT(fc.ping_times.back().seconds(), 2.5);
  }
  EXPECT_LT(fc.ping_times.back().seconds(), 4.0) << "pings after the recording window are not recorded";

  // Ground truth beside the file: one left-camera pose per recorded left frame, stamped with
  // the frame's file pts (the time base lsd_slam_cli writes), on the gantry orbit (r = 0.75 m
  // about the tank centre (0.1, 0.1), camera 0.55 m above the floor, arm sweeping).
  EXPECT_EQ(JsonStr(json, "ground_truth"), (dir_ / "rec.groundtruth.tum").string());
  const Trajectory gt = ReadTumTrajectory(dir_ / "rec.groundtruth.tum");
  ASSERT_EQ(gt.size(), fc.video[0].size());
  EXPECT_EQ(JsonInt(json, "ground_truth_poses"), left);
  double min_yaw = 1e9, max_yaw = -1e9;
  for (size_t i = 0; i < gt.size(); ++i) {
    ASSERT_NEAR(gt[i].t, fc.video[0][i].seconds(), 1e-8) << "pose " << i;
    const Eigen::Vector2d arm = gt[i].p.head<2>() - Eigen::Vector2d(0.1, 0.1);
    EXPECT_NEAR(arm.norm(), 0.75, 1e-6) << "pose " << i;
    EXPECT_NEAR(gt[i].p.z(), 0.55, 1e-6) << "pose " << i;
    EXPECT_NEAR(gt[i].q.norm(), 1.0, 1e-6);
    const double yaw = std::atan2(arm.y(), arm.x()) * 180 / M_PI;
    min_yaw = std::min(min_yaw, yaw);
    max_yaw = std::max(max_yaw, yaw);
  }
  // (Under TSan a few frames from the orbit's slow minimum-jerk start may be all there is.)
  if (!kSlowBuild) {
    EXPECT_GT(max_yaw - min_yaw, 10.0) << "the head orbits while recording";
  }
  const StereoCalibration calib = ReadStereoCalibration(dir_ / "rec.calibration.yaml");
  EXPECT_EQ(calib.left.width, 320);
  EXPECT_EQ(calib.left.height, 240);
  EXPECT_NEAR(calib.T.norm(), 0.15, 1e-9);  // the simulated rig's baseline
  const SonarExtrinsic ext = ReadSonarExtrinsic(dir_ / "rec.sonar_extrinsic.yaml");
  EXPECT_NEAR(ext.t.norm(), std::hypot(0.075, 0.10, 0.03), 1e-9);  // sonar under the rig, behind the lens
  {
    ve::MovReader r(file);
    ASSERT_TRUE(r.metadata().count("serdp_calibration"));
    EXPECT_EQ(r.metadata().at("serdp_calibration"), Slurp(dir_ / "rec.calibration.yaml"));
  }

  // serdp_player extracts every frame of both tracks and the sonar messages.
  const fs::path player = test::ToolDir() / "serdp_player";
  ASSERT_TRUE(fs::exists(player)) << player << " not built (the suite builds every tool)";
  const fs::path ex = dir_ / "extract";
  std::string out;
  ASSERT_EQ(test::RunCommand(player.string() + " -q " + file.string() + " --extract " + ex.string(), &out), 0) << out;
  auto count = [](const fs::path& d) {
    int64_t n = 0;
    if (fs::is_directory(d))
      for (const auto& e : fs::directory_iterator(d)) n += e.path().extension() == ".png" ? 1 : 0;
    return n;
  };
  EXPECT_EQ(count(ex / "left"), left);
  EXPECT_EQ(count(ex / "right"), right);
  ASSERT_TRUE(fs::exists(ex / "sonar" / "pings.raw"));
  EXPECT_GT(fs::file_size(ex / "sonar" / "pings.raw"), static_cast<uintmax_t>(16 * pings));
}

TEST_F(RecorderTest, SigintFinalizesAFullyIndexedFile) {
  const fs::path file = dir_ / "int.mov";
  Child c = Spawn({"--sim", "--stereo", "--size", "320x240", "-o", file.string()}, dir_);
  WaitForRecordingStart(c);
  std::this_thread::sleep_for(std::chrono::seconds(kSlowBuild ? 10 : 3));
  kill(c.pid, SIGINT);
  EXPECT_EQ(Wait(c), 130);
  const std::string json = Slurp(c.out);
  EXPECT_EQ(JsonStr(json, "stop_reason"), "signal");
  EXPECT_NE(json.find("\"finalized\": true"), std::string::npos) << json;
  const FileContents fc = ReadBack(file);
  EXPECT_FALSE(fc.fragmented);
  EXPECT_FALSE(fc.truncated);
  ASSERT_EQ(fc.video.size(), 2u);
  EXPECT_GT(fc.video[0].size(), kSlowBuild ? 0u : 5u);
  EXPECT_EQ(static_cast<int64_t>(fc.video[0].size()), JsonInt(json, "left", "frames"));
  EXPECT_EQ(static_cast<int64_t>(fc.video[1].size()), JsonInt(json, "right", "frames"));
  EXPECT_EQ(fc.pings, JsonInt(json, "pings"));
}

TEST_F(RecorderTest, SigkillLeavesAReadableFile) {
  const fs::path file = dir_ / "kill.mov";
  Child c = Spawn({"--sim", "--stereo", "--size", "320x240", "-o", file.string()}, dir_);
  WaitForRecordingStart(c);
  std::this_thread::sleep_for(std::chrono::seconds(kSlowBuild ? 10 : 3));
  kill(c.pid, SIGKILL);
  EXPECT_EQ(Wait(c), 128 + SIGKILL);
  const FileContents fc = ReadBack(file);
  EXPECT_TRUE(fc.fragmented);
  ASSERT_EQ(fc.video.size(), 2u);
  // At most the open fragment (<= 1 s) is lost.
  EXPECT_GT(fc.video[0].size(), 3u);
  EXPECT_LE(fc.video[0].size() > fc.video[1].size() ? fc.video[0].size() - fc.video[1].size()
                                                    : fc.video[1].size() - fc.video[0].size(),
            31u);
  EXPECT_GT(fc.pings, 0);
}

TEST_F(RecorderTest, SonarOutageIsReportedAndNoVideoFrameIsLost) {
  const fs::path file = dir_ / "outage.mov";
  std::string json;
  // Under TSan the reconnect itself takes seconds: a longer recording leaves room after it.
  const int duration = kSlowBuild ? 14 : 8;
  ASSERT_EQ(RunRecorder({"--sim", "--stereo", "--duration", std::to_string(duration), "--size", "320x240",
                         "--sim-sonar-outage", "2:3", "-o", file.string()},
                        dir_, &json),
            0);
  const int64_t left = JsonInt(json, "left", "frames");
  const int64_t late = std::max<int64_t>(0, JsonInt(json, "source_render_late"));
  // 30 fps: every instant recorded or counted late (10% slack at the window's ends, see
  // above); never more frames than instants.
  EXPECT_GE(left + late, duration * 27) << json;
  EXPECT_LE(left, duration * 30 + 1) << json;
  EXPECT_EQ(left, JsonInt(json, "right", "frames"));
  EXPECT_EQ(left, JsonInt(json, "samples_captured")) << "every captured pair is in the file";
  EXPECT_EQ(PipelineDrops(json), "") << json;
  EXPECT_GE(JsonInt(json, "reconnects"), 1) << json;
  // The outage is reported as a disconnect gap of about 3 s starting near 2 s (plus the
  // time to reconnect).
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      json, m,
      std::regex("\"start_s\": ([0-9.]+), \"end_s\": ([0-9.]+), \"duration_s\": [0-9.]+, \"reason\": \"disconnect")))
      << json;
  const double start = std::stod(m[1]), end = std::stod(m[2]);
  EXPECT_NEAR(start, 2.0, 0.5);
  EXPECT_GE(end - start, 2.9);
  EXPECT_LT(end, duration - 0.5) << "pings must resume after the restart";
  const FileContents fc = ReadBack(file);
  ASSERT_EQ(fc.video.size(), 2u);
  EXPECT_EQ(static_cast<int64_t>(fc.video[0].size()), left);
  EXPECT_EQ(fc.pings, JsonInt(json, "pings"));
  // Video keeps coming during the outage (frames inside the gap are in the file).
  int64_t during = 0;
  for (auto t : fc.video[0]) during += (t.seconds() > start + 0.5 && t.seconds() < end - 0.5) ? 1 : 0;
  EXPECT_GT(during, 0);
  // The file has pings on both sides of the gap.
  bool before = false, after = false;
  for (auto t : fc.ping_times) {
    before |= t.seconds() < start + 0.01;
    after |= t.seconds() > end - 0.01;
  }
  EXPECT_TRUE(before && after);
}

TEST_F(RecorderTest, WriteFailureStopsCleanlyWithAReadableFile) {
  const fs::path file = dir_ / "full.mov";
  std::string json;
  // A 3 MB file-size limit in the child: writes past it fail with EFBIG (a fragment holds up to
  // ~1 s of video + sonar, so the limit must leave room for a few).
  const int rc = RunRecorder(
      {"--sim", "--stereo", "--duration", kSlowBuild ? "90" : "30", "--size", "320x240", "-o", file.string()}, dir_,
      &json, kSlowBuild ? 1'000'000 : 3'000'000);
  EXPECT_EQ(rc, 74);
  EXPECT_EQ(JsonStr(json, "stop_reason"), "write_error") << json;
  const std::string err = Slurp(dir_ / "stderr.log");
  EXPECT_NE(err.find("failed"), std::string::npos) << err;
  EXPECT_LT(JsonNum(json, "duration_s"), kSlowBuild ? 85.0 : 25.0);  // stopped by the error, not the duration
  const FileContents fc = ReadBack(file);
  ASSERT_EQ(fc.video.size(), 2u);
  EXPECT_GT(fc.video[0].size(), kSlowBuild ? 0u : 5u);
}

TEST_F(RecorderTest, StartPausedWaitsForSigusr1AndOutputDirNaming) {
  Child c =
      Spawn({"--sim", "--size", "160x120", "--start-paused", "--frames", "15", "--output-dir", (dir_ / "out").string()},
            dir_);
  for (int i = 0; i < 600 && Slurp(c.err).find("waiting for SIGUSR1") == std::string::npos; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  EXPECT_TRUE(!fs::exists(dir_ / "out") || fs::is_empty(dir_ / "out")) << "nothing recorded while paused";
  kill(c.pid, SIGUSR1);
  EXPECT_EQ(Wait(c), 0);
  const std::string json = Slurp(c.out);
  EXPECT_EQ(JsonStr(json, "stop_reason"), "frames");
  EXPECT_EQ(JsonInt(json, "cam0", "frames"), 15);
  const std::string name = fs::path(JsonStr(json, "file")).filename().string();
  EXPECT_TRUE(std::regex_match(name, std::regex("vid_[0-9]{8}_[0-9]{6}\\.mov"))) << name;
  EXPECT_TRUE(fs::exists(dir_ / "out" / name));
}

TEST_F(RecorderTest, EurocFolderStereoRecordsEveryPair) {
  SERDP_REQUIRE_SHARED("euroc-v101-micro/mav0/cam0/data.csv");
  const fs::path file = dir_ / "euroc.mov";
  std::string json;
  ASSERT_EQ(RunRecorder({"--camera", "euroc:" + (test::SharedDataDir() / "euroc-v101-micro").string(), "--stereo",
                         "--fast", "-o", file.string()},
                        dir_, &json),
            0);
  EXPECT_EQ(JsonStr(json, "stop_reason"), "end_of_input");
  EXPECT_EQ(JsonInt(json, "left", "frames"), 95);
  EXPECT_EQ(JsonInt(json, "right", "frames"), 95);
  EXPECT_EQ(JsonInt(json, "source_missing_file"), 4);  // reported, not silent
  const FileContents fc = ReadBack(file);
  ASSERT_EQ(fc.video.size(), 2u);
  ASSERT_EQ(fc.video[0].size(), 95u);
  // File time keeps the dataset's 20 Hz spacing, whatever the read speed.
  EXPECT_NEAR(static_cast<double>(fc.video[0][94] - fc.video[0][0]), 1403715277962142976.0 - 1403715273262142976.0,
              1e6);
}

// The command: nothing listens on 59999. Before: exit 0 with 0 pings, silently.
TEST_F(RecorderTest, UnreachableSonarExits66OrRecordsVideoWithSonarOptional) {
  const fs::path file = dir_ / "nosonar.mov";
  const std::vector<std::string> args = {"--camera", "sim",     "--sonar", "127.0.0.1:59999", "--duration", "1",
                                         "--size",   "160x120", "-o",      file.string()};
  const Child c = Spawn(args, dir_);
  EXPECT_EQ(Wait(c), 66);
  const std::string err = Slurp(c.err);
  EXPECT_NE(err.find("sonar 127.0.0.1:59999: not connected within 5 s"), std::string::npos) << err;
  EXPECT_NE(err.find("Connection refused"), std::string::npos) << err;
  EXPECT_NE(err.find("retrying in"), std::string::npos) << err;  // the client's warnings
  EXPECT_FALSE(fs::exists(file));                                // refused before any file was written

  std::vector<std::string> optional = args;
  optional.push_back("--sonar-optional");
  const Child o = Spawn(optional, dir_);
  ASSERT_EQ(Wait(o), 0) << Slurp(o.err);
  const std::string json = Slurp(o.out), oerr = Slurp(o.err);
  EXPECT_TRUE(fs::exists(file));
  EXPECT_GE(JsonInt(json, "cam0", "frames"), 1) << json;  // video was recorded
  EXPECT_EQ(JsonInt(json, "pings"), 0) << json;
  EXPECT_EQ(JsonInt(json, "connects", "sonar"), 0) << json;
  EXPECT_GT(JsonInt(json, "connect_failures", "sonar"), 0) << json;
  // The gap covers the whole recording, with the reason.
  EXPECT_NE(json.find("sonar never connected"), std::string::npos) << json;
  EXPECT_NEAR(JsonNum(json, "duration_s"), 1.0, 0.5) << json;
  EXPECT_NE(oerr.find("RECORDING VIDEO WITHOUT SONAR"), std::string::npos) << oerr;
  EXPECT_NE(oerr.find("NO SONAR DATA"), std::string::npos) << oerr;
}

TEST_F(RecorderTest, BadCommandLinesGiveClearExitCodes) {
  std::string json;
  EXPECT_EQ(RunRecorder({"--camera", "nonsense:x"}, dir_, &json), 2);
  EXPECT_EQ(RunRecorder({"--sim", "--duration", "1", "--frames", "3"}, dir_, &json), 2);
  EXPECT_EQ(RunRecorder({"--sim", "--size", "320by240"}, dir_, &json), 2);
  EXPECT_EQ(RunRecorder({"--sim", "--codec", "h264"}, dir_, &json), 2);
  EXPECT_EQ(RunRecorder({"--camera", "folder:/nonexistent/serdp"}, dir_, &json), 66);
  EXPECT_EQ(RunRecorder({"--sim", "--size", "160x120", "--frames", "2", "-o", "/nonexistent/dir/x.mov"}, dir_, &json),
            73);
}

}  // namespace
}  // namespace serdp
