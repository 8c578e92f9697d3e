// serdp_bench_videoencoder: writer throughput (2 x WxH ProRes) and PNG extraction speed, each
// against the ffmpeg CLI doing the same work on the same data in the same run. Not a test.
#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "common/run_tool.h"
#include "core/logging.h"
#include "videoencoder/extract.h"
#include "videoencoder/reader.h"
#include "videoencoder/writer.h"

namespace {
namespace fs = std::filesystem;
namespace ve = serdp::videoencoder;

double Seconds(std::chrono::steady_clock::time_point a) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
}

int Run(const std::string& cmd) {
  spdlog::info("$ {}", cmd);
  return std::system((cmd + " > /dev/null 2>&1").c_str());
}

// A moving synthetic scene: gradients + noise + shapes, so ProRes has real work to do.
std::vector<cv::Mat> MakeFrames(int w, int h, int n) {
  std::vector<cv::Mat> out;
  cv::RNG rng(7);
  cv::Mat base(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      base.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>(x * 255 / w), static_cast<uint8_t>(y * 255 / h),
                                           static_cast<uint8_t>((x + y) % 256));
  for (int i = 0; i < n; ++i) {
    cv::Mat f = base.clone();
    cv::circle(f, {(i * 17) % w, h / 2}, h / 6, cv::Scalar(20, 200, 90), -1);
    cv::Mat noise(h, w, CV_8UC3);
    rng.fill(noise, cv::RNG::NORMAL, 0, 8);
    f += noise;
    out.push_back(f);
  }
  return out;
}

int BenchMain(int argc, char** argv) {
  CLI::App app{"videoencoder benchmark: MovWriter and serdp_player extraction vs the ffmpeg CLI"};
  std::string dir = "/tmp/serdp_ve_bench", encoder = "prores_aw";
  int width = 1920, height = 1080, frames = 60;
  app.add_option("--dir", dir, "scratch directory (removed afterwards)")->capture_default_str();
  app.add_option("--width", width)->capture_default_str();
  app.add_option("--height", height)->capture_default_str();
  app.add_option("--frames", frames, "frames per track")->capture_default_str();
  app.add_option("--encoder", encoder, "prores_aw | prores_ks")->capture_default_str();
  serdp::tools::Parse(app, argc, argv);
  serdp::InitLogging({-1});
  fs::remove_all(dir);
  fs::create_directories(dir);
  const auto images = MakeFrames(width, height, frames);
  const fs::path raw = fs::path(dir) / "frames.bgr";  // ffmpeg reads it from the page cache
  {
    std::ofstream o(raw, std::ios::binary);
    for (const auto& f : images)
      o.write(reinterpret_cast<const char*>(f.data), static_cast<std::streamsize>(f.total() * 3));
  }
  // 1. Writer: 2 tracks, same frames, same encoder and profile.
  ve::WriterOptions wo;
  wo.video = {{"left", width, height, 30, ""}, {"right", width, height, 30, ""}};
  wo.sonar = false;
  wo.encoder = ve::ParseProresEncoder(encoder);
  const fs::path ours = fs::path(dir) / "ours.mov";
  auto t0 = std::chrono::steady_clock::now();
  double finalize = 0;
  {
    ve::MovWriter w(ours, wo);
    for (int i = 0; i < frames; ++i) {
      const serdp::Timestamp t(1'000'000'000LL + i * 33'333'333LL);
      w.AddVideoFrame(0, t, images[static_cast<size_t>(i)]);
      w.AddVideoFrame(1, t + 100'000, images[static_cast<size_t>(i)]);
    }
    finalize = w.Close().finalize_seconds;
  }
  const double t_ours = Seconds(t0);
  const std::string in = "-f rawvideo -pix_fmt bgr24 -s " + std::to_string(width) + "x" + std::to_string(height) +
                         " -r 30 -i " + raw.string();
  t0 = std::chrono::steady_clock::now();
  Run("ffmpeg -y " + in + " " + in + " -map 0:v -map 1:v -c:v " + encoder + " -profile:v 2 -pix_fmt yuv422p10le " +
      (fs::path(dir) / "ffmpeg.mov").string());
  const double t_ff = Seconds(t0);
  const double fps_ours = 2.0 * frames / t_ours, fps_ff = 2.0 * frames / t_ff;
  std::printf(
      "writer 2x%dx%d %s standard: serdp %.1f frames/s (%.2f s incl. %.2f s indexing), ffmpeg CLI %.1f frames/s "
      "(%.2f s), ratio %.2fx\n",
      width, height, encoder.c_str(), fps_ours, t_ours, finalize, fps_ff, t_ff, fps_ours / fps_ff);

  // 2. Extraction to PNG: serdp writes both tracks, ffmpeg track 0; compared per frame.
  ve::MovReader reader(ours);
  ve::ExtractOptions eo;
  eo.out_dir = fs::path(dir) / "x_ours";
  t0 = std::chrono::steady_clock::now();
  const auto res = ve::Extract(reader, eo);
  const double t_x = Seconds(t0);
  fs::create_directories(fs::path(dir) / "x_ff");
  t0 = std::chrono::steady_clock::now();
  Run("ffmpeg -y -i " + ours.string() + " -map 0:v:0 " + (fs::path(dir) / "x_ff" / "%06d.png").string());
  const double t_xf = Seconds(t0);
  const double xf_ours = static_cast<double>(res.frames) / t_x, xf_ff = frames / t_xf;
  std::printf(
      "extract PNG %dx%d: serdp %.1f frames/s (%lld frames of both tracks in %.2f s), ffmpeg CLI %.1f frames/s "
      "(%d frames in %.2f s), ratio %.2fx\n",
      width, height, xf_ours, static_cast<long long>(res.frames), t_x, xf_ff, frames, t_xf, xf_ours / xf_ff);
  fs::remove_all(dir);
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return serdp::tools::RunTool("serdp_bench_videoencoder", argc, argv, BenchMain); }
