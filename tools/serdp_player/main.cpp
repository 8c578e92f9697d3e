// serdp_player: inspect and extract a serdp recording (.mov), export it as MCAP with ROS 2
// messages. See docs/container.md, docs/ros.md.
#include <CLI/CLI.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/highgui.hpp>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <thread>

#include "common/run_tool.h"
#include "common/signals.h"
#include "common/topic_flags.h"
#include "core/error.h"
#include "core/exit_codes.h"
#include "core/logging.h"
#include "core/output.h"
#include "core/progress.h"
#include "core/yaml.h"
#include "input/input.h"
#include "ros/export/export.h"
#include "station/player.h"
#include "videoencoder/extract.h"
#include "videoencoder/reader.h"

namespace {

constexpr const char* kExitCodes =
    "Exit codes: 0 ok, 2 usage, 65 not a QuickTime file / corrupt, 66 input missing or unreadable,\n"
    "73 output cannot be created or exists (without --force), 74 I/O error while writing, 70 internal error,\n"
    "130 stopped by SIGINT/SIGTERM (outputs finalized up to there), 1 other.";

int Run(int argc, char** argv) {
  using namespace serdp;
  namespace ve = serdp::videoencoder;
  CLI::App app{"Inspect, extract and play serdp recordings (ProRes video + gpmd sonar QuickTime files)"};
  app.footer(kExitCodes);
  std::string file, extract_dir, euroc_dir, format = "png", export_mcap, images = "raw", compression = "zstd";
  input::RosTopics topics;
  double from = 0;
  double to = -1;
  int every = 1, verbosity = 0, threads = 0, png_level = 1;
  bool info = false, sonar_png = false, no_overlay = false, play = false, quiet = false, force = false;
  app.add_option("FILE", file, "recording (.mov)")->required();
  app.add_flag("--info", info, "print tracks, counts and times as JSON on stdout");
  app.add_option("--extract", extract_dir,
                 "write DIR/<left|right|cam0>/NNNNNN.png, DIR/sonar/pings.raw, DIR/index.csv");
  app.add_option("--from", from, "start time in seconds (file time)")->check(CLI::NonNegativeNumber);
  app.add_option("--to", to, "end time in seconds, inclusive (default: end of file)")->check(CLI::NonNegativeNumber);
  app.add_option("--every", every, "keep every Nth video frame of each track")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--format", format, "image format: png (8-bit) | tiff16 (16-bit)")
      ->check(CLI::IsMember({"png", "tiff16"}))
      ->capture_default_str();
  app.add_flag("--sonar-png", sonar_png,
               "also write a fan image per ping: DIR/sonar/NNNNNN.png, with range rings (m) and bearing labels");
  app.add_flag("--no-overlay", no_overlay, "fan images without range rings and labels (the raw fan)");
  app.add_option("--euroc", euroc_dir, "write an EuRoC folder: DIR/mav0/cam0|cam1/data/<ns>.png + data.csv");
  app.add_flag("--play", play, "pace samples in real time; show windows when a display exists");
  app.add_option("--threads", threads, "image-writing threads (0 = all cores)")->capture_default_str();
  app.add_option("--png-level", png_level, "PNG zlib level 0-9")->check(CLI::Range(0, 9))->capture_default_str();
  app.add_flag("--force", force, "write into a non-empty --extract / --euroc folder (never over FILE)");
  app.add_option("--export-mcap", export_mcap, "write OUT.mcap with ROS 2 messages (docs/ros.md)");
  app.add_option("--images", images, "--export-mcap images: raw (sensor_msgs/Image) | png | jpeg (CompressedImage)")
      ->check(CLI::IsMember({"raw", "png", "jpeg"}))
      ->capture_default_str();
  app.add_option("--mcap-compression", compression, "--export-mcap chunk compression: zstd | lz4 | none")
      ->check(CLI::IsMember({"zstd", "lz4", "none"}))
      ->capture_default_str();
  std::string ui, ui_token, slam_dir;
  auto* ui_opt = app.add_option("--ui", ui,
                                "[ADDR:]PORT: play FILE in the browser (docs/station.md), 127.0.0.1 unless ADDR; "
                                "runs until SIGINT/SIGTERM");
  app.add_option("--ui-token", ui_token, "token the page must present (default: random when ADDR is not loopback)")
      ->needs(ui_opt);
  app.add_option("--slam-dir", slam_dir,
                 "lsd_slam_cli -o folder to show with --ui (default: X.trajectory.tum / X.cloud.ply beside X.mov)")
      ->needs(ui_opt);
  tools::AddTopicFlags(app, topics);
  app.add_flag("-q,--quiet", quiet, "no progress bar, warnings only");
  app.add_flag("-v,--verbose", verbosity, "more logging (-vv: trace)");
  tools::Parse(app, argc, argv);
  InitLogging({quiet ? -1 : verbosity});
  const tools::SignalStop signals;  // before the reader's threads start
  if (!info && extract_dir.empty() && euroc_dir.empty() && !play && export_mcap.empty() && ui.empty())
    throw InvalidArgument("nothing to do: give --info, --extract DIR, --euroc DIR, --export-mcap OUT, --play or --ui");
  if (sonar_png && extract_dir.empty()) throw InvalidArgument("--sonar-png needs --extract DIR");
  if (to >= 0 && to < from) throw InvalidArgument("--to must not be before --from");
  if (!std::filesystem::is_regular_file(file)) throw NoInputError(file + ": no such file");
  if (access(file.c_str(), R_OK) != 0) throw NoInputError(file + ": not readable");
  if (!ui.empty()) {
    if (info || !extract_dir.empty() || !euroc_dir.empty() || play || !export_mcap.empty())
      throw InvalidArgument("--ui goes alone (no --info, --extract, --euroc, --export-mcap, --play)");
    station::PlayerOptions po;
    station::ParseListen(ui, &po.station);
    po.station.token = ui_token;
    po.file = file;
    po.slam_dir = slam_dir;
    station::Player player(po);
    player.Start();
    std::cerr << "serdp_player: station: open " << player.url() << "\n" << std::flush;
    while (!signals.interrupted()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    player.Stop();
    return exit_code::kInterrupted;
  }
  if (!extract_dir.empty()) CheckOutput(extract_dir, OutputKind::kFolder, force, {file}, "--extract");
  if (!euroc_dir.empty()) CheckOutput(euroc_dir, OutputKind::kFolder, force, {file}, "--euroc");
  if (!export_mcap.empty()) CheckOutput(export_mcap, OutputKind::kFile, force, {file}, "--export-mcap");

  if (!export_mcap.empty()) {
    if (info || !extract_dir.empty() || !euroc_dir.empty() || play)
      throw InvalidArgument("--export-mcap goes alone (no --info, --extract, --euroc, --play)");
    ros::ExportOptions xo;
    xo.from_s = from;
    if (to >= 0) xo.to_s = to;
    xo.images = ros::ParseImageEncoding(images);
    xo.png_level = png_level;
    xo.mcap.compression = ros::ParseCompression(compression);
    input::InputOptions io;
    io.topics = topics;
    io.stereo = input::Open(file,
                            [&] {
                              auto probe = io;
                              probe.stereo = false;
                              probe.decode = false;
                              return probe;
                            }())
                    ->cameras() > 1;
    auto in = input::Open(file, io);
    ProgressBar bar(in->frame_count(), "export", quiet);
    const auto res = ros::ExportMcap(*in, export_mcap, xo, [&](int64_t done) { bar.Update(done); });
    bar.Finish();
    spdlog::info("{} -> {}: {}", file, export_mcap, res.ToString());
    return exit_code::kOk;
  }
  if (info) std::cout << ve::InfoJson(file) << std::flush;
  if (extract_dir.empty() && euroc_dir.empty() && !play) return exit_code::kOk;
  ve::ReaderOptions ro;
  ro.depth = format == "tiff16" ? 16 : 8;
  auto reader = std::make_unique<ve::MovReader>(file, ro);
  if (reader->recovery().truncated) spdlog::warn("{}: {}", file, reader->recovery().ToString());

  ve::ExtractOptions eo;
  eo.out_dir = extract_dir;
  eo.euroc_dir = euroc_dir;
  eo.from_s = from;
  if (to >= 0) eo.to_s = to;
  eo.every = every;
  eo.format = format == "tiff16" ? ve::ImageFormat::kTiff16 : ve::ImageFormat::kPng;
  eo.sonar_png = sonar_png;
  eo.sonar_overlay = !no_overlay;
  eo.png_compression = png_level;
  eo.writer_threads = threads;
  eo.play = play;
  eo.stop = signals.token();

  const char* display = std::getenv("DISPLAY");
  bool windows = play && display && *display;
  ve::SampleCallback show;
  if (windows) {
    show = [&](const ve::Sample& s, const ve::MovReader& r) {
      if (!windows) return;
      try {
        if (auto* v = std::get_if<ve::VideoSample>(&s)) {
          if (!v->image.empty())
            cv::imshow(r.tracks()[static_cast<size_t>(r.video_tracks()[static_cast<size_t>(v->track)])].role, v->image);
        } else if (auto view = std::get<ve::SonarSample>(s).View()) {
          cv::imshow("sonar", ve::RenderSonarFan(*view, !no_overlay));
        }
        cv::waitKey(1);
      } catch (const cv::Exception& e) {
        spdlog::warn("no display ({}); playing without windows", e.what());
        windows = false;
      }
    };
  } else if (play) {
    spdlog::info("no display: playing without windows");
  }
  int64_t total = 0;
  for (const auto& t : reader->tracks())
    if (t.kind == ve::TrackKind::kVideo || t.kind == ve::TrackKind::kSonar) total += t.sample_count;
  ProgressBar bar(total, "extract", quiet || play);
  auto res = ve::Extract(*reader, eo, show, [&](int64_t done, int64_t) { bar.Update(done); });
  bar.Finish();
  YamlWriter opts;  // the options it ran with, in each output folder
  eo.Describe(opts.Field("input", file));
  for (const auto& dir : {eo.out_dir, eo.euroc_dir})
    if (!dir.empty()) opts.Save(dir / "options.yaml");
  if (res.frames_unreadable > 0)
    spdlog::warn("{}: {} video frames did not decode and were skipped (not in index.csv)", file, res.frames_unreadable);
  spdlog::info("{}: {}", file, res.ToString());
  return res.interrupted ? exit_code::kInterrupted : exit_code::kOk;
}

}  // namespace

int main(int argc, char** argv) { return serdp::tools::RunTool("serdp_player", argc, argv, Run); }
