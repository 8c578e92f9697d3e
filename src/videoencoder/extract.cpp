#include "videoencoder/extract.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <thread>

#include "core/error.h"
#include "core/error_kinds.h"
#include "core/image_writer.h"
#include "core/json.h"
#include "core/output.h"
#include "core/yaml.h"
#include "oculus/fan_image.h"

namespace serdp::videoencoder {
namespace fs = std::filesystem;

namespace {

std::string Index6(int64_t i) {
  char b[32];
  std::snprintf(b, sizeof(b), "%06lld", static_cast<long long>(i));
  return b;
}

void MakeDir(const fs::path& d) {
  std::error_code ec;
  fs::create_directories(d, ec);
  SERDP_CHECK_THROW(!ec && fs::is_directory(d), CantCreateError, "cannot create directory ", d.string(), ": ",
                    ec.message());
}

}  // namespace

std::string InfoJson(const fs::path& file) {
  ReaderOptions ro;
  ro.video = false;
  ro.decode_video = false;
  MovReader reader(file, ro);
  int64_t pings = 0, valid = 0, bytes = 0;
  while (auto s = reader.Next()) {
    if (auto* p = std::get_if<SonarSample>(&*s)) {
      ++pings;
      bytes += static_cast<int64_t>(p->bytes->size());
      if (oculus::ValidatePing(*p->bytes).empty()) ++valid;
    }
  }
  std::ostringstream o;
  o << "{\n  \"file\": \"" << JsonEscape(file.string()) << "\",\n";
  const auto& rec = reader.recovery();
  o << "  \"recovery\": {\"complete\": " << (rec.truncated ? "false" : "true")
    << ", \"fragmented\": " << (rec.fragmented ? "true" : "false") << ", \"file_bytes\": " << rec.file_bytes
    << ", \"usable_bytes\": " << rec.usable_bytes << ", \"fragments\": " << rec.fragments << ", \"summary\": \""
    << JsonEscape(rec.ToString()) << "\"},\n";
  o << "  \"tracks\": [\n";
  const auto& tracks = reader.tracks();
  for (size_t i = 0; i < tracks.size(); ++i) {
    const auto& t = tracks[i];
    o << "    {\"stream\": " << t.stream_index << ", \"kind\": \"" << ToString(t.kind) << "\", \"role\": \""
      << JsonEscape(t.role) << "\", \"codec\": \"" << JsonEscape(t.codec) << "\", \"codec_tag\": \""
      << JsonEscape(t.codec_tag) << "\", \"width\": " << t.width << ", \"height\": " << t.height
      << ", \"frame_rate\": " << JsonNumber(t.frame_rate) << ", \"sample_count\": " << t.sample_count
      << ", \"first_pts_s\": " << JsonNumber(t.first_pts_s) << ", \"last_pts_s\": " << JsonNumber(t.last_pts_s) << "}"
      << (i + 1 < tracks.size() ? "," : "") << "\n";
  }
  o << "  ],\n";
  o << "  \"sonar\": {\"pings\": " << pings << ", \"oculus_pings\": " << valid << ", \"bytes\": " << bytes
    << ", \"corrupt_samples\": " << reader.corrupt_samples() << "},\n";
  o << "  \"metadata\": {";
  bool first = true;
  for (const auto& [k, v] : reader.metadata()) {
    o << (first ? "\n" : ",\n") << "    \"" << JsonEscape(k) << "\": \"" << JsonEscape(v) << "\"";
    first = false;
  }
  o << (first ? "}" : "\n  }") << "\n}\n";
  return o.str();
}

void ExtractOptions::Validate() const {
  SERDP_CHECK_ARG(!out_dir.empty() || !euroc_dir.empty() || play, "nothing to do: give an output directory");
  SERDP_CHECK_ARG(from_s >= 0, "--from ", from_s, " must be >= 0");
  SERDP_CHECK_ARG(!to_s || *to_s >= from_s, "--to ", to_s.value_or(0), " must be >= --from ", from_s);
  SERDP_CHECK_ARG(every >= 1, "--every ", every, " must be >= 1");
  SERDP_CHECK_ARG(png_compression >= 0 && png_compression <= 9, "PNG compression ", png_compression, " not in [0, 9]");
  SERDP_CHECK_ARG(writer_threads >= 0 && writer_threads <= 64, "writer_threads not in [0, 64]");
}

void ExtractOptions::Describe(YamlWriter& y) const {
  y.Field("out_dir", out_dir);
  y.Field("euroc_dir", euroc_dir);
  y.Field("from_s", from_s);
  y.Field("to_s", to_s);
  y.Field("every", every);
  y.Field("format", format == ImageFormat::kPng ? "png" : "tiff16");
  y.Field("sonar_png", sonar_png);
  y.Field("sonar_overlay", sonar_overlay);
  y.Field("png_compression", png_compression);
  y.Field("writer_threads", writer_threads);
  y.Field("play", play);
}

std::string ExtractResult::ToString() const {
  std::ostringstream os;
  os << frames << " frames, " << pings << " pings (" << samples << " samples in range)";
  if (frames_unreadable) os << ", " << frames_unreadable << " unreadable frames skipped";
  if (interrupted) os << ", interrupted";
  return os.str();
}

cv::Mat RenderSonarFan(const oculus::PingView& ping, bool overlay) {
  const int nr = ping.n_ranges(), nb = ping.n_beams();
  SERDP_CHECK_ARG(nr > 0 && nb > 1, "RenderSonarFan: empty ping");
  // Rect image: rows = range bins, cols = beams, scaled to 8 bit.
  cv::Mat rect(nr, nb, CV_8UC1);
  const double scale = 255.0 / std::max<uint32_t>(1, ping.max_sample_value());
  for (int r = 0; r < nr; ++r) {
    auto* row = rect.ptr<uint8_t>(r);
    for (int b = 0; b < nb; ++b) row[b] = cv::saturate_cast<uint8_t>(ping.sample(r, b) * scale);
  }
  std::vector<double> bearing(static_cast<size_t>(nb));
  for (int b = 0; b < nb; ++b) bearing[static_cast<size_t>(b)] = ping.bearing_rad(b);
  const double half = std::max(std::abs(bearing.front()), std::abs(bearing.back()));
  const int h = nr;
  const int w = std::max(2, 2 * static_cast<int>(std::ceil(nr * std::sin(std::min(half, M_PI / 2)))));
  cv::Mat mapx(h, w, CV_32FC1), mapy(h, w, CV_32FC1);
  const double cx = w / 2.0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double dx = x + 0.5 - cx, dy = h - (y + 0.5);
      const double range = std::hypot(dx, dy);
      const double az = std::atan2(dx, dy);
      float bx = -1;
      if (az >= bearing.front() && az <= bearing.back()) {
        const auto it = std::upper_bound(bearing.begin(), bearing.end(), az);
        const size_t hi = std::min(static_cast<size_t>(it - bearing.begin()), bearing.size() - 1);
        const size_t lo = hi > 0 ? hi - 1 : 0;
        const double span = bearing[hi] - bearing[lo];
        bx = static_cast<float>(lo + (span > 0 ? (az - bearing[lo]) / span : 0));
      }
      mapx.at<float>(y, x) = bx;
      mapy.at<float>(y, x) = range < nr ? static_cast<float>(range) : -1.f;
    }
  }
  cv::Mat fan, color;
  cv::remap(rect, fan, mapx, mapy, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::applyColorMap(fan, color, cv::COLORMAP_INFERNO);
  color.setTo(cv::Scalar(0, 0, 0), (mapx < 0) | (mapy < 0));
  // One pixel per range bin, apex at the bottom centre.
  if (overlay) oculus::DrawFanOverlay(color, ping, {cx, static_cast<double>(h)}, 1.0 / ping.range_resolution(), {});
  return color;
}

ExtractResult Extract(MovReader& reader, const ExtractOptions& opt, const SampleCallback& on_sample,
                      const ProgressCallback& progress) {
  opt.Validate();
  const auto& tracks = reader.tracks();
  const auto& vt = reader.video_tracks();
  const bool frames = !opt.out_dir.empty();
  std::vector<std::string> roles;
  for (int v : vt) roles.push_back(tracks[static_cast<size_t>(v)].role);
  std::ofstream index, pings;
  if (frames) {
    MakeDir(opt.out_dir);
    for (const auto& r : roles) MakeDir(opt.out_dir / r);
    if (reader.sonar_track() >= 0) {
      MakeDir(opt.out_dir / "sonar");
      pings.open(opt.out_dir / "sonar" / "pings.raw", std::ios::binary | std::ios::trunc);
      SERDP_CHECK_THROW(pings.good(), CantCreateError, "cannot create ",
                        (opt.out_dir / "sonar" / "pings.raw").string());
    }
    index.open(opt.out_dir / "index.csv", std::ios::trunc);
    SERDP_CHECK_THROW(index.good(), CantCreateError, "cannot create ", (opt.out_dir / "index.csv").string());
    index << "stream,kind,index,pts_s,file\n";
  }
  // EuRoC: left/cam0 -> mav0/cam0, right/cam1 -> mav0/cam1 (grey PNG, data.csv in ns).
  std::vector<std::unique_ptr<std::ofstream>> euroc_csv(vt.size());
  std::vector<std::string> euroc_cam(vt.size());
  if (!opt.euroc_dir.empty()) {
    for (size_t i = 0; i < vt.size() && i < 2; ++i) {
      euroc_cam[i] = "cam" + std::to_string(roles[i] == "right" || roles[i] == "cam1" ? 1 : 0);
      const fs::path cam = opt.euroc_dir / "mav0" / euroc_cam[i];
      MakeDir(cam / "data");
      euroc_csv[i] = std::make_unique<std::ofstream>(cam / "data.csv", std::ios::trunc);
      SERDP_CHECK_THROW(euroc_csv[i]->good(), CantCreateError, "cannot create ", (cam / "data.csv").string());
      *euroc_csv[i] << "#timestamp [ns],filename\n";
    }
  }
  std::vector<int> params;
  const char* ext = ".png";
  if (opt.format == ImageFormat::kPng) {
    params = {cv::IMWRITE_PNG_COMPRESSION, opt.png_compression};
  } else {
    ext = ".tiff";
    params = {cv::IMWRITE_TIFF_COMPRESSION, 1};  // uncompressed
  }
  ImageWriterPool pool(opt.writer_threads, params);
  ImageWriterPool fan_pool(1, {cv::IMWRITE_PNG_COMPRESSION, opt.png_compression});

  int64_t total = 0;
  for (const auto& t : tracks)
    if (t.kind == TrackKind::kVideo || t.kind == TrackKind::kSonar) total += t.sample_count;
  if (opt.from_s > 0) reader.Seek(Timestamp::FromSeconds(opt.from_s));
  ExtractResult res;
  uint64_t ping_offset = 0;
  const auto wall_start = std::chrono::steady_clock::now();
  std::optional<int64_t> first_pts;
  int64_t done = 0;
  char pts_buf[64];
  while (!(res.interrupted = opt.stop.stop_requested())) {
    auto s = reader.Next();
    if (!s) break;
    const Timestamp pts = std::visit([](const auto& x) { return x.pts; }, *s);
    if (opt.to_s && pts.seconds() > *opt.to_s + 1e-9) break;
    if (opt.play) {
      if (!first_pts) first_pts = pts.ns;
      if (!SleepUntil(wall_start + std::chrono::nanoseconds(pts.ns - *first_pts), opt.stop)) continue;
    }
    ++res.samples;
    if (progress) progress(++done, total);
    if (on_sample) on_sample(*s, reader);
    std::snprintf(pts_buf, sizeof(pts_buf), "%.9f", pts.seconds());
    if (auto* v = std::get_if<VideoSample>(&*s)) {
      if (v->index % opt.every != 0 || v->image.empty()) continue;
      const auto ti = static_cast<size_t>(v->track);
      if (frames) {
        const std::string rel = roles[ti] + "/" + Index6(v->index) + ext;
        index << roles[ti] << ",video," << v->index << "," << pts_buf << "," << rel << "\n";
        pool.Write(opt.out_dir / rel, v->image);
      }
      if (ti < euroc_csv.size() && euroc_csv[ti]) {
        cv::Mat grey;
        cv::cvtColor(v->image, grey, cv::COLOR_BGR2GRAY);
        if (grey.depth() == CV_16U) grey.convertTo(grey, CV_8U, 1.0 / 257);
        const std::string name = std::to_string(pts.ns) + ".png";
        *euroc_csv[ti] << pts.ns << "," << name << "\n";
        pool.Write(opt.euroc_dir / "mav0" / euroc_cam[ti] / "data" / name, grey);
      }
      ++res.frames;
    } else {
      const auto& p = std::get<SonarSample>(*s);
      if (frames) {
        pings.write(reinterpret_cast<const char*>(p.bytes->data()), static_cast<std::streamsize>(p.bytes->size()));
        std::string file = "sonar/pings.raw@" + std::to_string(ping_offset) + ":" + std::to_string(p.bytes->size());
        ping_offset += p.bytes->size();
        if (opt.sonar_png) {
          std::string err;
          if (auto view = p.View(&err)) {
            file = "sonar/" + Index6(p.index) + ".png";
            fan_pool.Write(opt.out_dir / file, RenderSonarFan(*view, opt.sonar_overlay));
          } else {
            spdlog::warn("ping {} is not an Oculus ping result ({}); no fan image", p.index, err);
          }
        }
        index << "sonar,sonar," << p.index << "," << pts_buf << "," << file << "\n";
      }
      ++res.pings;
    }
    pool.Check();
  }
  pool.Finish();
  fan_pool.Finish();
  if (frames) {
    index.flush();
    pings.flush();
    SERDP_CHECK_THROW(index.good() && (!pings.is_open() || pings.good()), WriteError, "writing to ",
                      opt.out_dir.string(), " failed");
  }
  for (size_t i = 0; i < euroc_csv.size(); ++i)
    if (euroc_csv[i]) {
      euroc_csv[i]->close();
      SERDP_CHECK_THROW(!euroc_csv[i]->fail(), WriteError, "writing ",
                        (opt.euroc_dir / "mav0" / euroc_cam[i] / "data.csv").string(), " failed");
    }
  res.frames_unreadable = reader.corrupt_frames();
  if (res.interrupted) spdlog::warn("stopped: {} samples extracted, outputs finalized up to there", res.samples);
  return res;
}

}  // namespace serdp::videoencoder
