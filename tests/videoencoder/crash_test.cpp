// A writer process killed with SIGKILL mid-recording leaves a file that ffprobe and our reader
// read, missing at most the last (open) fragment of about one second.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <thread>

#include "ve_test_util.h"
#include "videoencoder/reader.h"
#include "videoencoder/writer.h"

namespace serdp::videoencoder {
namespace {

// Child: records in real time and reports every accepted sample's file pts on `fd`.
[[noreturn]] void RecordForever(const std::filesystem::path& path, int fd) {
  WriterOptions o;
  o.video = {{"left", 160, 120, 30, ""}, {"right", 160, 120, 30, ""}};
  const Clock& clock = SteadyClock::Instance();
  const Timestamp t0 = clock.Now();
  o.start_time = t0;
  MovWriter w(path, o);
  const cv::Mat f = testing::MakeFrame(0, 160, 120);
  const auto ping = testing::Blob(5000, 1);
  for (int i = 0;; ++i) {
    std::this_thread::sleep_until(std::chrono::steady_clock::time_point(std::chrono::nanoseconds(t0.ns)) +
                                  std::chrono::microseconds(i * 33'333));
    const Timestamp t = clock.Now();
    char line[64];
    if (w.AddVideoFrame(0, t, f) && w.AddVideoFrame(1, t + 1000, f)) {
      const int n = std::snprintf(line, sizeof(line), "V %lld\n", static_cast<long long>(t - t0));
      if (write(fd, line, static_cast<size_t>(n)) < 0) _exit(3);
    }
    if (i % 3 == 1 && w.AddSonar(t + 5'000'000, ping)) {
      const int n = std::snprintf(line, sizeof(line), "S %lld\n", static_cast<long long>(t + 5'000'000 - t0));
      if (write(fd, line, static_cast<size_t>(n)) < 0) _exit(3);
    }
  }
}

TEST(Crash, SigkillLosesAtMostTheOpenFragment) {
  const auto dir = test::TempDir();
  const auto path = dir / "crashed.mov";
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    close(fds[0]);
    RecordForever(path, fds[1]);
  }
  close(fds[1]);
  std::this_thread::sleep_for(std::chrono::milliseconds(3300));
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  std::string reported;
  char buf[4096];
  ssize_t n;
  while ((n = read(fds[0], buf, sizeof(buf))) > 0) reported.append(buf, static_cast<size_t>(n));
  close(fds[0]);
  double last_v = -1, last_s = -1;
  int sent_v = 0, sent_s = 0;
  for (size_t p = 0; p < reported.size();) {
    const size_t e = reported.find('\n', p);
    if (e == std::string::npos) break;
    const double t = std::stod(reported.substr(p + 2, e - p - 2)) * 1e-9;
    if (reported[p] == 'V') {
      last_v = t;
      ++sent_v;
    } else {
      last_s = t;
      ++sent_s;
    }
    p = e + 1;
  }
  ASSERT_GT(sent_v, 20);  // real-time pacing: fewer under TSan or load; the loss bound below is what matters
  ASSERT_GT(sent_s, 5);

  // ffprobe reads it.
  int rc = 0;
  const std::string probe = testing::Ffprobe(
      "-count_packets -show_entries stream=index,codec_tag_string,nb_read_packets -of csv=p=0 " + path.string(), &rc);
  EXPECT_EQ(rc, 0) << probe;
  EXPECT_NE(probe.find("0,apcn,"), std::string::npos) << probe;
  EXPECT_NE(probe.find("2,gpmd,"), std::string::npos) << probe;

  // Our reader reads every recovered sample and says how much it recovered.
  MovReader r(path);
  std::cout << "recovery: " << r.recovery().ToString() << "\n";
  EXPECT_TRUE(r.recovery().fragmented);
  double got_v[2] = {-1, -1}, got_s = -1;
  int count_v[2] = {0, 0}, count_s = 0;
  while (auto s = r.Next()) {
    if (auto* v = std::get_if<VideoSample>(&*s)) {
      ASSERT_FALSE(v->image.empty());
      got_v[v->track] = v->pts.seconds();
      ++count_v[v->track];
    } else {
      got_s = std::get<SonarSample>(*s).pts.seconds();
      ++count_s;
    }
  }
  std::cout << "submitted " << sent_v << " frame pairs up to " << last_v << " s and " << sent_s << " pings up to "
            << last_s << " s; recovered " << count_v[0] << "/" << count_v[1] << " frames up to " << got_v[0]
            << " s and " << count_s << " pings up to " << got_s << " s\n";
  // Lost: the open fragment (<= 1 s) plus what was still queued in memory, which the bounded
  // encoder queue (8 frames = 0.27 s at 30 fps) limits.
  for (int k = 0; k < 2; ++k) EXPECT_GE(got_v[k], last_v - 1.0 - 0.27);
  EXPECT_GE(got_s, last_s - 1.0 - 0.27);
  EXPECT_LE(std::abs(count_v[0] - count_v[1]), 1);  // the kill may split a stereo pair
  EXPECT_GE(count_v[0], sent_v - 30 - 8 - 1);

  // A copy cut in the middle of its last fragment is still read up to the fragment before.
  const auto cut = dir / "cut.mov";
  std::filesystem::copy_file(path, cut);
  const auto full = r.recovery().usable_bytes;
  std::filesystem::resize_file(cut, full - 1000);
  MovReader rc2(cut);
  EXPECT_TRUE(rc2.recovery().truncated);
  EXPECT_LT(rc2.recovery().usable_bytes, full - 1000);
  EXPECT_EQ(rc2.recovery().fragments, r.recovery().fragments - 1);
  int64_t n2 = 0;
  while (rc2.Next()) ++n2;
  EXPECT_GT(n2, 0);
  EXPECT_LT(n2, count_v[0] + count_v[1] + count_s);
}

}  // namespace
}  // namespace serdp::videoencoder
