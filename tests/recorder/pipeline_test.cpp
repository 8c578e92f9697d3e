// The recorder library driven in-process (no subprocess): the simulated sensor head or an
// image folder as the source, the real MOV writer, the files read back with MovReader.
// Frame-exact checks run "fast" (the sim head renders as fast as it can) on a ManualClock,
// so frame times -- and with them the duration stop -- do not depend on the machine's speed.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <signal.h>
#include <sys/resource.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <thread>

#include "core/exit_codes.h"
#include "core/time.h"
#include "core/trajectory.h"
#include "recorder/camera_source.h"
#include "recorder/read_back.h"
#include "recorder/recorder.h"
#include "test_util.h"
#include "videoencoder/reader.h"

namespace serdp::recorder {
namespace {

namespace fs = std::filesystem;
namespace ve = serdp::videoencoder;

using test::FileContents;
using test::ReadBack;

// The simulated head at a small size, quiet, writing to dir/name.
RecorderOptions SimOptions(const fs::path& dir, const std::string& name) {
  RecorderOptions o;
  o.camera = "sim";
  o.size = cv::Size(160, 120);
  o.output = dir / name;
  o.status_line = false;
  return o;
}

TEST(StopReason, NamesAndExitCodesAreTheSummaryContract) {
  const std::vector<std::pair<StopReason, std::string>> names = {{StopReason::kDuration, "duration"},
                                                                 {StopReason::kFrames, "frames"},
                                                                 {StopReason::kEndOfInput, "end_of_input"},
                                                                 {StopReason::kSignal, "signal"},
                                                                 {StopReason::kKey, "key"},
                                                                 {StopReason::kOperator, "operator"},
                                                                 {StopReason::kDiskLow, "disk_low"},
                                                                 {StopReason::kWriteError, "write_error"},
                                                                 {StopReason::kError, "error"}};
  for (const auto& [r, name] : names) {
    EXPECT_EQ(ToString(r), name);
    RecorderSummary s;
    s.stop_reason = r;
    EXPECT_NE(s.ToJson().find("\"stop_reason\": \"" + name + "\""), std::string::npos) << s.ToJson();
  }
  EXPECT_EQ(StopExitCode(StopReason::kSignal), exit_code::kInterrupted);
  EXPECT_EQ(StopExitCode(StopReason::kWriteError), exit_code::kIoError);
  EXPECT_EQ(StopExitCode(StopReason::kDiskLow), exit_code::kIoError);
  EXPECT_EQ(StopExitCode(StopReason::kError), exit_code::kFailure);
  for (StopReason r :
       {StopReason::kDuration, StopReason::kFrames, StopReason::kEndOfInput, StopReason::kKey, StopReason::kOperator})
    EXPECT_EQ(StopExitCode(r), exit_code::kOk);
}

TEST(CameraSource, SimIsResolvedHereAndEverythingElseByBlackmagic) {
  ManualClock clock(Timestamp(0));
  blackmagic::SourceOptions so;
  so.clock = &clock;
  so.size = cv::Size(64, 48);
  so.stereo = true;
  so.realtime = false;
  auto sim = OpenCameraSource("sim", so);
  EXPECT_EQ(sim->info().name, "sim (stereo)");
  EXPECT_EQ(sim->info().size, cv::Size(64, 48));
  EXPECT_TRUE(sim->info().live);
  const auto f = sim->Read();
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->image.size(), cv::Size(64, 48));
  EXPECT_THROW(OpenCameraSource("sim:1", so), InvalidArgument);
  EXPECT_THROW(OpenCameraSource("folder:/nonexistent/serdp", so), IoError);  // blackmagic's
  EXPECT_THROW(OpenCameraSource("nonsense:x", so), InvalidArgument);
}

// 1 s at the head's 30 fps on a clock that never moves: frames 0..29 are inside the window,
// frame 30 (t = 1 s) stops the recording -- exactly 30 pairs whatever the machine's speed.
TEST(RecorderPipeline, DurationStopOnAManualClockRecordsEveryInstantOfTheWindow) {
  const fs::path dir = test::TempDir("recorder_duration");
  ManualClock clock(Timestamp(5'000'000'000));
  RecorderOptions o = SimOptions(dir, "dur.mov");
  o.stereo = true;
  o.duration_s = 1;
  o.realtime = false;
  o.queue_depth = 64;  // more than the run: the live sim source can never drop a sample
  o.clock = &clock;
  Recorder rec(o);
  const RecorderSummary s = rec.Run();
  EXPECT_EQ(s.stop_reason, StopReason::kDuration) << s.ToJson();
  EXPECT_EQ(s.exit_code, 0);
  EXPECT_TRUE(s.finalized);
  ASSERT_EQ(s.frames_written, (std::vector<int64_t>{30, 30})) << s.ToJson();
  EXPECT_EQ(s.samples_captured, 30);
  EXPECT_TRUE(s.drops.empty()) << s.ToJson();
  EXPECT_EQ(s.max_pair_skew_ms, 0);
  EXPECT_EQ(s.duration_s, 0) << "the manual clock never moved";
  const FileContents fc = ReadBack(o.output);
  EXPECT_FALSE(fc.fragmented);
  ASSERT_EQ(fc.video.size(), 2u);
  ASSERT_EQ(fc.video[0].size(), 30u);
  ASSERT_EQ(fc.video[1].size(), 30u);
  for (size_t k = 0; k < 30; ++k) {
    EXPECT_NEAR(static_cast<double>(fc.video[0][k].ns), k * 1e9 / 30, 1.2e4) << k;  // 90 kHz ticks
    EXPECT_EQ(fc.video[0][k], fc.video[1][k]) << k;
  }
  // One ground-truth pose per left frame, on the file's time base, on the 1 s orbit.
  const Trajectory gt = ReadTumTrajectory(GroundTruthPath(o.output));
  ASSERT_EQ(gt.size(), 30u);
  EXPECT_EQ(s.ground_truth_poses, 30);
  for (size_t k = 0; k < gt.size(); ++k) EXPECT_NEAR(gt[k].t, fc.video[0][k].seconds(), 1e-8);
  EXPECT_NEAR((gt.front().p.head<2>() - Eigen::Vector2d(0.1, 0.1)).norm(), 0.75, 1e-6);
  EXPECT_TRUE(fs::exists(CalibrationPath(o.output)));
  EXPECT_TRUE(fs::exists(SonarExtrinsicPath(o.output)));
}

TEST(RecorderPipeline, FramesStopAfterTheRequestedInstants) {
  const fs::path dir = test::TempDir("recorder_frames");
  ManualClock clock(Timestamp(0));
  RecorderOptions o = SimOptions(dir, "frames.mov");
  o.max_frames = 7;
  o.realtime = false;
  o.queue_depth = 64;
  o.sim_trajectory = "static";
  o.clock = &clock;
  Recorder rec(o);
  const RecorderSummary s = rec.Run();
  EXPECT_EQ(s.stop_reason, StopReason::kFrames);
  EXPECT_EQ(s.track_names, std::vector<std::string>{"cam0"});
  EXPECT_EQ(s.frames_written, std::vector<int64_t>{7});
  EXPECT_EQ(s.samples_captured, 7);
  EXPECT_EQ(ReadBack(o.output).video.at(0).size(), 7u);
  // The static head does not move.
  const Trajectory gt = ReadTumTrajectory(GroundTruthPath(o.output));
  ASSERT_EQ(gt.size(), 7u);
  EXPECT_LT((gt.back().p - gt.front().p).norm(), 1e-12);
}

TEST(RecorderPipeline, AnImageFolderEndsWithEndOfInput) {
  const fs::path dir = test::TempDir("recorder_folder");
  const fs::path images = dir / "images";
  fs::create_directories(images);
  for (int k = 0; k < 6; ++k) {
    cv::Mat img(96, 128, CV_8UC3, cv::Scalar(20 * k, 100, 200 - 20 * k));
    ASSERT_TRUE(cv::imwrite((images / ("f" + std::to_string(k) + ".png")).string(), img));
  }
  ManualClock clock(Timestamp(0));
  RecorderOptions o;
  o.camera = "folder:" + images.string();
  o.fps = 10;
  o.realtime = false;
  o.output = dir / "folder.mov";
  o.status_line = false;
  o.clock = &clock;
  Recorder rec(o);
  const RecorderSummary s = rec.Run();
  EXPECT_EQ(s.stop_reason, StopReason::kEndOfInput) << s.ToJson();
  EXPECT_EQ(s.exit_code, 0);
  EXPECT_EQ(s.frames_written, std::vector<int64_t>{6});
  EXPECT_TRUE(s.ground_truth.empty()) << "ground truth only for the simulated head";
  const FileContents fc = ReadBack(o.output);
  ASSERT_EQ(fc.video.at(0).size(), 6u);
  EXPECT_NEAR(fc.video[0][5].seconds(), 0.5, 1e-4);  // the folder's 10 fps spacing
}

TEST(RecorderPipeline, BadSpecsAndOutputsThrowAtSetUp) {
  const fs::path dir = test::TempDir("recorder_setup");
  RecorderOptions o = SimOptions(dir, "x.mov");
  o.camera = "nonsense:x";
  EXPECT_THROW(Recorder(o).Run(), InvalidArgument);
  o.camera = "sim:extra";
  EXPECT_THROW(Recorder(o).Run(), InvalidArgument);
  o.camera = "folder:/nonexistent/serdp";
  EXPECT_THROW(Recorder(o).Run(), IoError);
  o = SimOptions(dir, "x.mov");
  o.output = "/nonexistent/dir/x.mov";
  EXPECT_THROW(Recorder(o).Run(), OutputError);
  o = SimOptions(dir, "x.mov");
  o.codec = "h264";
  EXPECT_THROW(Recorder{o}, InvalidArgument);
}

// A stop request from another thread (what the tool's signal watcher does), real time.
TEST(RecorderPipeline, SignalStopFinalizesAndExitsWith130) {
  const fs::path dir = test::TempDir("recorder_signal");
  RecorderOptions o = SimOptions(dir, "sig.mov");
  o.stereo = true;
  Recorder rec(o);
  std::thread stopper([&rec] {
    while (!rec.recording()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::this_thread::sleep_for(std::chrono::milliseconds(700));
    rec.RequestStop(StopReason::kSignal);
    rec.RequestStop(StopReason::kKey);  // the first request wins
  });
  const RecorderSummary s = rec.Run();
  stopper.join();
  EXPECT_EQ(s.stop_reason, StopReason::kSignal);
  EXPECT_EQ(s.exit_code, exit_code::kInterrupted);
  EXPECT_TRUE(s.finalized);
  ASSERT_EQ(s.frames_written.size(), 2u);
  EXPECT_EQ(s.frames_written[0], s.frames_written[1]);
  const FileContents fc = ReadBack(o.output);
  EXPECT_FALSE(fc.fragmented);
  EXPECT_EQ(static_cast<int64_t>(fc.video.at(0).size()), s.frames_written[0]);
}

TEST(RecorderPipeline, DiskWatchdogStopsWithDiskLowAndStillFinalizes) {
  const fs::path dir = test::TempDir("recorder_disk");
  RecorderOptions o = SimOptions(dir, "disk.mov");
  o.min_free_mb = int64_t{1} << 40;  // more than any disk: the first status check trips
  o.status_interval_s = 0.2;
  o.duration_s = 30;
  Recorder rec(o);
  const RecorderSummary s = rec.Run();
  EXPECT_EQ(s.stop_reason, StopReason::kDiskLow) << s.ToJson();
  EXPECT_EQ(s.exit_code, exit_code::kIoError);
  EXPECT_NE(s.error.find("disk nearly full"), std::string::npos) << s.error;
  EXPECT_LT(s.duration_s, 20);
  EXPECT_TRUE(s.finalized);
  EXPECT_TRUE(fs::exists(o.output));
}

// The embedded head with its sonar (Oculus simulator on loopback, the real client), real
// time: every ping received is written, outside the window, or a counted writer drop.
TEST(RecorderPipeline, EveryReceivedPingIsAccountedFor) {
  const fs::path dir = test::TempDir("recorder_pings");
  RecorderOptions o = SimOptions(dir, "pings.mov");
  o.sim = true;
  o.sonar = "auto";
  o.duration_s = 3;
  Recorder rec(o);
  const RecorderSummary s = rec.Run();
  EXPECT_EQ(s.stop_reason, StopReason::kDuration) << s.ToJson();
  EXPECT_GE(s.pings_written, 1) << s.ToJson();
  EXPECT_GE(s.sonar_connects, 1);
  EXPECT_EQ(s.pings_received, s.pings_written + s.pings_not_recording + s.sonar_drops()) << s.ToJson();
  const FileContents fc = ReadBack(o.output);
  EXPECT_EQ(fc.pings, s.pings_written);
  EXPECT_EQ(fc.valid_pings, s.pings_written) << "every sample is a whole Oculus message";
  EXPECT_EQ(static_cast<int64_t>(fc.video.at(0).size()), s.frames_written.at(0));
}

// A file-size limit on this process (soft, restored after): writes past it fail with EFBIG,
// the recorder stops with write_error and the file stays readable up to there.
TEST(RecorderPipeline, WriteErrorStopsCleanlyWithAReadableFile) {
  const fs::path dir = test::TempDir("recorder_write_error");
  RecorderOptions o = SimOptions(dir, "full.mov");
  o.size = cv::Size(320, 240);
  o.stereo = true;
  o.duration_s = 30;
  rlimit saved{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &saved), 0);
  const rlim_t limit = 3'000'000;
  if (saved.rlim_max != RLIM_INFINITY && saved.rlim_max < limit) GTEST_SKIP() << "hard file-size limit too low";
  auto* old_handler = std::signal(SIGXFSZ, SIG_IGN);  // EFBIG instead of a kill
  RecorderSummary s;
  {
    Recorder rec(o);
    rlimit rl{limit, saved.rlim_max};
    ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &rl), 0);
    s = rec.Run();
    setrlimit(RLIMIT_FSIZE, &saved);
  }
  std::signal(SIGXFSZ, old_handler);
  EXPECT_EQ(s.stop_reason, StopReason::kWriteError) << s.ToJson();
  EXPECT_EQ(s.exit_code, exit_code::kIoError);
  EXPECT_NE(s.error.find("failed"), std::string::npos) << s.error;
  EXPECT_LT(s.duration_s, 25) << "stopped by the error, not the duration";
  EXPECT_FALSE(fs::exists(o.output.string() + ".indexing")) << "the writer removes its partial copy";
  const FileContents fc = ReadBack(o.output);
  ASSERT_EQ(fc.video.size(), 2u);
  EXPECT_GT(fc.video[0].size(), 5u);
}

}  // namespace
}  // namespace serdp::recorder
