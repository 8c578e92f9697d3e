// serdp_recorder: record synchronized stereo video + sonar into one QuickTime file.
// Contract and exit codes: docs/recorder.md.
#include <CLI/CLI.hpp>
#include <pthread.h>
#include <spdlog/spdlog.h>

#include <csignal>
#include <cstdio>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include "common/run_tool.h"
#include "common/sibling.h"
#include "common/size_arg.h"
#include "core/error.h"
#include "core/exit_codes.h"
#include "core/logging.h"
#include "recorder/recorder.h"
#include "station/station.h"

namespace {

bool ParseOutage(const std::string& s, double* at, double* dur) {
  char extra = 0;
  return std::sscanf(s.c_str(), "%lf:%lf%c", at, dur, &extra) == 2 && *at >= 0 && *dur >= 0;
}

int Run(int argc, char** argv) {
  using namespace serdp;
  // Signals go to one watcher thread (sigwait), never to a worker: block them before any
  // thread starts. A file-size limit must become an EFBIG write error, not a kill.
  sigset_t sigs;
  sigemptyset(&sigs);
  for (int s : {SIGINT, SIGTERM, SIGUSR1, SIGUSR2}) sigaddset(&sigs, s);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);
  std::signal(SIGXFSZ, SIG_IGN);
  std::signal(SIGPIPE, SIG_IGN);

  CLI::App app{
      "Record synchronized stereo video and imaging sonar into one QuickTime file (ProRes tracks + gpmd sonar "
      "track). Headless: records at once and stops on --duration/--frames, SIGINT or SIGTERM, always finalizing "
      "the file. Prints a JSON summary on stdout."};
  recorder::RecorderOptions o;
  std::string size_str, outage_str, output, output_dir;
  int verbosity = 0;
  bool quiet = false, fast = false, bench = false;
  int camera_address = 255;
  app.add_option(
         "--camera", o.camera,
         "sim | folder:DIR | euroc:DIR | video:FILE[,FILE2] | FILE.mcap | FILE.bag | v4l2:DEV[,DEV2] | decklink[:N]")
      ->capture_default_str();
  app.add_flag("--stereo", o.stereo, "record two cameras (left, right) paired by timestamp within 1/120 s");
  auto* sonar_opt =
      app.add_option("--sonar", o.sonar, "none | auto | IP[:PORT] (Oculus sonar; default none, auto with --sim)");
  app.add_flag("--sonar-optional", o.sonar_optional,
               "a sonar that does not connect within 5 s: record video alone (warned, gap counted) instead of exit 66");
  app.add_flag("--sim", o.sim, "embedded sensor head: simulated cameras + an Oculus simulator on loopback");
  auto* dur = app.add_option("--duration", o.duration_s, "stop after S seconds of recording (0 = until SIGINT/SIGTERM)")
                  ->check(CLI::NonNegativeNumber);
  auto* frames = app.add_option("--frames", o.max_frames, "stop after N capture instants (pairs when stereo)")
                     ->check(CLI::NonNegativeNumber);
  dur->excludes(frames);
  auto* out_opt = app.add_option("-o,--output", output, "output file (FILE.mov)");
  auto* dir_opt =
      app.add_option("--output-dir", output_dir, "output directory; file vid_YYYYMMDD_HHMMSS.mov (local time)");
  out_opt->excludes(dir_opt);
  app.add_flag("--force", o.overwrite, "replace an existing -o FILE.mov and its side files (never an input)");
  app.add_option("--size", size_str, "frame size WxH (sim/V4L2: requested; files: resized)");
  app.add_option("--fps", o.fps, "frame rate (sim/V4L2/image folders; 0 = the source's own)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--codec", o.codec, "ProRes encoder")
      ->check(CLI::IsMember({"prores_aw", "prores_ks"}))
      ->capture_default_str();
  app.add_option("--profile", o.profile, "ProRes profile")
      ->check(CLI::IsMember({"proxy", "lt", "standard", "hq"}))
      ->capture_default_str();
  app.add_flag("--start-paused", o.start_paused,
               "wait for SIGUSR1 (or \\ in the preview, or the station's record button) before recording");
  app.add_option("--min-free-mb", o.min_free_mb,
                 "stop cleanly when free disk space (beyond what finalizing needs) drops below this")
      ->capture_default_str();
  app.add_flag("--display", o.display, "preview window with camera-control keys (needs DISPLAY)");
  std::string ui;
  station::StationOptions so;
  auto* ui_opt = app.add_option("--ui", ui,
                                "[ADDR:]PORT: serve the operator's page (docs/station.md), 127.0.0.1 "
                                "unless ADDR is given; prints the address to open");
  app.add_option("--ui-token", so.token, "token the page must present (default: random when ADDR is not loopback)")
      ->needs(ui_opt);
  app.add_flag("--slam", so.slam,
               "run the stereo SLAM on the live pairs: the page's 3D view, X.trajectory.tum + "
               "X.cloud.ply beside X.mov (needs --ui)")
      ->needs(ui_opt);
  app.add_option("--calib", so.slam_calib, "stereo calibration for --slam (default: the one a --sim recording writes)");
  auto* fuse_opt =
      app.add_flag("--fuse", so.fuse,
                   "fuse the pings with the --slam poses: occupied voxels in the page's 3D view; at the end "
                   "X.occupied.ply, X.mesh.ply, X.fusion.json beside X.mov from every ping and frame of the file "
                   "(needs --slam)");
  bool live_only = false;
  app.add_flag("--fuse-live-only", live_only,
               "--fuse: write the live grid at the end instead of fusing the whole file with the final poses")
      ->needs(fuse_opt);
  app.add_option("--extrinsic", so.fuse_extrinsic,
                 "camera-to-sonar extrinsic for --fuse (default: the one a --sim recording writes)");
  app.add_option("--queue", o.queue_depth, "capture samples buffered in front of the encoders")->capture_default_str();
  app.add_option("--camera-address", camera_address, "camera-control destination: 1, 2 or 255 (all)")
      ->check(CLI::IsMember({1, 2, 255}))
      ->capture_default_str();
  app.add_flag("--fast", fast, "file sources: read as fast as possible instead of at the recorded speed");
  app.add_flag("--loop", o.loop, "file sources: start over at the end");
  app.add_option("--sonar-gap", o.sonar_gap_s, "report sonar silences longer than this (s)")->capture_default_str();
  app.add_option("--ping-rate", o.ping_rate, "sonar ping rate asked for")
      ->check(CLI::IsMember({"normal", "high", "highest", "low", "lowest"}))
      ->capture_default_str();
  bool synthetic_sonar = false;
  app.add_flag("--sim-synthetic-sonar", synthetic_sonar,
               "embedded simulator: the oculus synthetic sphere scene instead of pings rendered from the tank");
  app.add_flag("--sim-head-sonar", o.sim_head_sonar, "embedded simulator: pings from the tank (the default)")
      ->group("");
  app.add_option("--sim-ping-hz", o.sim_ping_hz, "embedded simulator: cap the ping rate (Hz)");
  app.add_option("--sim-trajectory", o.sim_trajectory,
                 "simulated head motion: orbit (tank gantry, r = 0.75 m, over --duration) | static | TUM file")
      ->capture_default_str();
  app.add_option("--sim-sonar-outage", outage_str,
                 "test hook: AT:SECONDS stop the embedded sonar simulator at AT s for SECONDS")
      ->group("");
  app.add_flag("--bench", bench,
               "benchmark instead of recording: sustained stereo rates (--size, --fps, --duration per size) and "
               "encode throughput vs the ffmpeg CLI; JSON on stdout");
  app.add_flag("-v", verbosity, "more logging (-vv trace)");
  app.add_flag("-q,--quiet", quiet, "warnings and errors only");
  app.footer(
      "Exit codes: 0 done, 2 bad command line, 66 camera/sonar input cannot be opened, 73 output cannot be "
      "created or exists (without --force), 74 write error or disk nearly full (file kept readable/finalized up to "
      "there), 130 stopped by "
      "SIGINT/SIGTERM (file finalized), 1 other errors.");
  tools::Parse(app, argc, argv);
  InitLogging(LogOptions{quiet ? -1 : verbosity});
  o.status_line = !quiet;
  o.realtime = !fast;
  o.camera_address = static_cast<uint8_t>(camera_address);
  o.output = output;
  o.output_dir = output_dir;
  if (o.sim && sonar_opt->count() == 0) o.sonar = "auto";
  if (synthetic_sonar) o.sim_head_sonar = false;
  if (!size_str.empty() && !tools::ParseFrameSize(size_str, &o.size.width, &o.size.height))
    throw InvalidArgument("--size must be WxH (e.g. 1920x1080), got '" + size_str + "'");
  if (!outage_str.empty() && !ParseOutage(outage_str, &o.sim_sonar_outage_at_s, &o.sim_sonar_outage_s))
    throw InvalidArgument("--sim-sonar-outage must be AT:SECONDS");

  if (bench) {  // bench/recorder, with the flags it shares with a recording
    std::vector<std::string> args{"--codec", o.codec, "--profile", o.profile};
    if (!size_str.empty()) args.insert(args.end(), {"--size", size_str});
    if (o.fps > 0) args.insert(args.end(), {"--fps", std::to_string(o.fps)});
    if (o.duration_s > 0) args.insert(args.end(), {"--duration", std::to_string(o.duration_s)});
    tools::ExecSibling("serdp_bench_recorder", args);
  }

  o.live_view = !ui.empty();
  recorder::Recorder rec(o);
  if (so.fuse && !so.slam) throw InvalidArgument("--fuse needs --slam (its poses)");
  so.fuse_final_pass = !live_only;
  const auto ui_station = station::StartStation(rec, ui, so);
  if (ui_station) std::cerr << "serdp_recorder: station: open " << ui_station->url() << "\n" << std::flush;
  // Signal watcher: SIGINT/SIGTERM stop, SIGUSR1 toggles recording, SIGUSR2 ends the watcher.
  std::thread watcher([&rec, sigs] {
    while (true) {
      int sig = 0;
      if (sigwait(&sigs, &sig) != 0) continue;
      if (sig == SIGUSR2) return;
      if (sig == SIGUSR1) {
        rec.ToggleRecording();
      } else {
        spdlog::warn("{} received: stopping and finalizing", sig == SIGINT ? "SIGINT" : "SIGTERM");
        rec.RequestStop(recorder::StopReason::kSignal);
      }
    }
  });
  // Ends the watcher on every way out of Run (a set-up error is thrown through).
  struct StopWatcher {
    std::thread& t;
    ~StopWatcher() {
      pthread_kill(t.native_handle(), SIGUSR2);
      t.join();
    }
  };
  recorder::RecorderSummary summary;
  {
    StopWatcher stop{watcher};
    summary = rec.Run();
  }
  std::cout << summary.ToJson() << std::flush;
  // The recording stopped by itself (signal, write error, ...): its own exit code, and the
  // error line the way RunTool prints one.
  if (!summary.error.empty()) std::cerr << tools::ErrorLine("serdp_recorder", summary.error) << "\n";
  return summary.exit_code;
}

}  // namespace

int main(int argc, char** argv) { return serdp::tools::RunTool("serdp_recorder", argc, argv, Run); }
