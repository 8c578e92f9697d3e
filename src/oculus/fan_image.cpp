#include "oculus/fan_image.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.h"

namespace serdp::oculus {

void FanImageOptions::Validate() const {
  SERDP_CHECK_ARG(width >= 64 && width <= 16384, "FanImageOptions.width must be in [64, 16384], got ", width);
  SERDP_CHECK_ARG(height == 0 || (height >= 64 && height <= 16384),
                  "FanImageOptions.height must be 0 or in [64, 16384], got ", height);
  SERDP_CHECK_ARG(range_rings >= 0 && range_rings <= 50, "FanImageOptions.range_rings must be in [0, 50]");
}

namespace {

double NiceStep(double span, int n) {
  const double raw = span / std::max(n, 1);
  const double p10 = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * p10 >= raw) return m * p10;
  return 10 * p10;
}

// Light text on a dark outline: readable on any part of the colour map.
void Label(cv::Mat& img, const std::string& txt, cv::Point at, double font, bool degree = false) {
  const int thick = std::max(1, static_cast<int>(std::lround(font * 2.5)));
  cv::putText(img, txt, at, cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar(0, 0, 0), thick + 2, cv::LINE_AA);
  cv::putText(img, txt, at, cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar(235, 235, 235), thick, cv::LINE_AA);
  if (degree) {  // Hershey fonts have no degree sign
    int base = 0;
    const cv::Size sz = cv::getTextSize(txt, cv::FONT_HERSHEY_SIMPLEX, font, thick, &base);
    const cv::Point c(at.x + sz.width + thick + 2, at.y - sz.height + 2);
    const int r = std::max(2, static_cast<int>(std::lround(font * 5)));
    cv::circle(img, c, r, cv::Scalar(0, 0, 0), thick + 2, cv::LINE_AA);
    cv::circle(img, c, r, cv::Scalar(235, 235, 235), thick, cv::LINE_AA);
  }
}

cv::Point At(cv::Point2d apex, double r_px, double deg) {
  const double t = deg * M_PI / 180.0;
  return {static_cast<int>(std::lround(apex.x + r_px * std::sin(t))),
          static_cast<int>(std::lround(apex.y - r_px * std::cos(t)))};
}

}  // namespace

void DrawFanOverlay(cv::Mat& img, const PingView& p, cv::Point2d apex, double px_per_m, const FanImageOptions& opt) {
  SERDP_CHECK_ARG(p.valid() && p.n_beams() > 1, "DrawFanOverlay: empty ping view");
  const double rmax = p.max_range();
  const double rmax_px = rmax * px_per_m;
  const double a0 = p.bearing_deg(0), a1 = p.bearing_deg(p.n_beams() - 1);
  const cv::Scalar line(190, 190, 190);
  // Text scales with the fan so labels stay readable on a 400 or a 2000 pixel image.
  const double font = std::clamp(rmax_px / 1400.0, 0.35, 1.2);
  int base = 0;
  if (opt.bearings) {
    const double step = NiceStep(a1 - a0, 4);
    for (double a = std::ceil(a0 / step) * step; a <= a1 + 1e-9; a += step)
      if (a > a0 + step * 0.3 && a < a1 - step * 0.3) cv::line(img, apex, At(apex, rmax_px, a), line, 1, cv::LINE_AA);
    for (double a : {a0, a1}) cv::line(img, apex, At(apex, rmax_px, a), line, 1, cv::LINE_AA);
    if (opt.labels) {
      // Inside the outer arc, centred on each line (the fan may touch the image's edge).
      for (double a = std::ceil(a0 / step) * step; a <= a1 + 1e-9; a += step) {
        if (a < a0 + step * 0.3 || a > a1 - step * 0.3) continue;
        char txt[16] = "0";
        if (std::abs(a) > 1e-9) std::snprintf(txt, sizeof txt, "%+.0f", a);
        const cv::Size sz = cv::getTextSize(txt, cv::FONT_HERSHEY_SIMPLEX, font, 1, &base);
        const cv::Point c = At(apex, rmax_px - sz.height * 2.0, a);
        Label(img, txt, {c.x - sz.width / 2, c.y + sz.height / 2}, font, true);
      }
    }
  }
  if (opt.range_rings > 0) {
    const double step = NiceStep(rmax, opt.range_rings);
    for (double r = step; r <= rmax + 1e-9; r += step) {
      const double rp = r * px_per_m;
      cv::ellipse(img, apex, cv::Size(static_cast<int>(std::lround(rp)), static_cast<int>(std::lround(rp))), 0,
                  -90 + a0, -90 + a1, line, 1, cv::LINE_AA);
      if (!opt.labels) continue;
      char txt[32];
      std::snprintf(txt, sizeof txt, step < 1 ? "%.2f m" : "%.1f m", r);
      // Just inside the starboard edge, above the ring.
      const cv::Size sz = cv::getTextSize(txt, cv::FONT_HERSHEY_SIMPLEX, font, 1, &base);
      const cv::Point e = At(apex, rp, a1);
      Label(img, txt, {e.x - sz.width - 6, e.y - 4}, font);
    }
  }
}

struct FanImageRenderer::Impl {
  FanImageOptions opt;
  // Cache key.
  int n_beams = -1, n_ranges = -1;
  double res = 0;
  std::vector<int16_t> bearings;
  // Cached geometry.
  cv::Mat map_x, map_y, mask;
  cv::Point2d apex;
  double scale = 0;  // px per metre
  int builds = 0;

  void Build(const PingView& p) {
    n_beams = p.n_beams();
    n_ranges = p.n_ranges();
    res = p.range_resolution();
    bearings = p.bearings_raw();
    ++builds;
    const double rmax = p.max_range();
    const double deg = M_PI / 180.0;
    const double th0 = bearings.front() * 0.01 * deg, th1 = bearings.back() * 0.01 * deg;
    // Metric extent of the fan (apex at the origin, y up).
    double xmin = std::min(0.0, rmax * std::sin(th0)), xmax = std::max(0.0, rmax * std::sin(th1));
    double ymax = (th0 <= 0 && th1 >= 0) ? rmax : rmax * std::max(std::cos(th0), std::cos(th1));
    double ymin = std::min({0.0, rmax * std::cos(th0), rmax * std::cos(th1)});
    if (xmax - xmin < 1e-9) xmax = xmin + 1e-3;
    const int margin = 24;
    const int w = opt.width;
    scale = (w - 2.0 * margin) / (xmax - xmin);
    int h = opt.height;
    if (h == 0) h = static_cast<int>(std::ceil((ymax - ymin) * scale)) + 2 * margin;
    scale = std::min(scale, (h - 2.0 * margin) / std::max(ymax - ymin, 1e-9));
    apex = cv::Point2d(w / 2.0 - (xmin + xmax) / 2.0 * scale, h - margin + ymin * scale);
    map_x.create(h, w, CV_32FC1);
    map_y.create(h, w, CV_32FC1);
    mask.create(h, w, CV_8UC1);
    std::vector<double> brg(bearings.size());
    for (size_t i = 0; i < brg.size(); ++i) brg[i] = bearings[i] * 0.01 * deg;
    for (int v = 0; v < h; ++v) {
      float* mx = map_x.ptr<float>(v);
      float* my = map_y.ptr<float>(v);
      uint8_t* mk = mask.ptr<uint8_t>(v);
      for (int u = 0; u < w; ++u) {
        const double x = (u - apex.x) / scale, y = (apex.y - v) / scale;
        const double r = std::hypot(x, y), th = std::atan2(x, y);
        const double row = r / res;  // bin i is at range i * res
        bool inside = row <= n_ranges - 1 && th >= brg.front() && th <= brg.back();
        double col = -1;
        if (inside) {
          const auto it = std::upper_bound(brg.begin(), brg.end(), th);
          const size_t i1 = std::min<size_t>(static_cast<size_t>(it - brg.begin()), brg.size() - 1);
          const size_t i0 = i1 == 0 ? 0 : i1 - 1;
          const double d = brg[i1] - brg[i0];
          col = i0 + (d > 0 ? (th - brg[i0]) / d : 0.0);
        }
        mx[u] = inside ? static_cast<float>(col) : -1.f;
        my[u] = inside ? static_cast<float>(row) : -1.f;
        mk[u] = inside ? 255 : 0;
      }
    }
  }

  bool Matches(const PingView& p) const {
    if (p.n_beams() != n_beams || p.n_ranges() != n_ranges || p.range_resolution() != res) return false;
    for (int b = 0; b < n_beams; ++b)
      if (p.bearing_raw(b) != bearings[static_cast<size_t>(b)]) return false;
    return true;
  }

  cv::Mat Render(const PingView& p) {
    if (!Matches(p)) Build(p);
    // Range x beam intensity image, 8-bit.
    cv::Mat rect(p.n_ranges(), p.n_beams(), CV_8UC1);
    double maxv = p.max_sample_value();
    if (opt.auto_contrast) {
      uint32_t m = 1;
      for (int r = 0; r < p.n_ranges(); ++r)
        for (int b = 0; b < p.n_beams(); ++b) m = std::max(m, p.sample(r, b));
      maxv = m;
    }
    const double k = 255.0 / maxv;
    for (int r = 0; r < p.n_ranges(); ++r) {
      uint8_t* dst = rect.ptr<uint8_t>(r);
      if (p.bytes_per_sample() == 1 && !opt.auto_contrast) {
        const auto row = p.row(r);
        std::copy(row.begin(), row.end(), dst);
      } else {
        for (int b = 0; b < p.n_beams(); ++b) dst[b] = cv::saturate_cast<uint8_t>(p.sample(r, b) * k);
      }
    }
    cv::Mat fan;
    cv::remap(rect, fan, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::Mat color;
    cv::applyColorMap(fan, color, cv::COLORMAP_INFERNO);
    cv::Mat out(color.size(), color.type(), cv::Scalar(0, 0, 0));
    color.copyTo(out, mask);
    DrawFanOverlay(out, p, apex, scale, opt);
    return out;
  }
};

FanImageRenderer::FanImageRenderer(FanImageOptions options) : impl_(std::make_unique<Impl>()) {
  options.Validate();
  impl_->opt = options;
}
FanImageRenderer::~FanImageRenderer() = default;

cv::Mat FanImageRenderer::Render(const PingView& ping) {
  SERDP_CHECK_ARG(ping.valid(), "FanImageRenderer: empty ping view");
  return impl_->Render(ping);
}

void FanImageRenderer::WritePng(const PingView& ping, const std::filesystem::path& path) {
  const cv::Mat img = Render(ping);
  bool ok = false;
  try {
    ok = cv::imwrite(path.string(), img);
  } catch (const cv::Exception& e) {
    throw IoError(path.string() + ": cannot write PNG: " + e.what());
  }
  SERDP_CHECK_THROW(ok, IoError, path.string(), ": cannot write PNG");
}

int FanImageRenderer::map_builds() const { return impl_->builds; }

}  // namespace serdp::oculus
