#include "eval/plot.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>

#include "core/error.h"
#include "core/error_kinds.h"
#include "core/yaml.h"

namespace serdp::eval {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Series {
  std::vector<double> x, y;
  cv::Scalar color;
  std::string name;
  int thickness = 2;
};

// "Nice" tick step (1, 2 or 5 times a power of ten) for about `target` intervals.
double NiceStep(double span, int target) {
  if (!(span > 0)) return 1.0;
  const double raw = span / target;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  const double m = raw / p;
  return (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * p;
}

std::string TickLabel(double v, double step) {
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, std::abs(v) < step * 1e-6 ? 0.0 : v);
  return buf;
}

// One set of axes inside `roi` of the canvas.
class Axes {
 public:
  Axes(cv::Mat canvas, cv::Rect roi, std::string title, std::string xlabel, std::string ylabel)
      : img_(std::move(canvas)), roi_(roi), title_(std::move(title)), xl_(std::move(xlabel)), yl_(std::move(ylabel)) {}

  void Add(Series s) { series_.push_back(std::move(s)); }
  void EqualAspect() { equal_ = true; }

  void Draw() {
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (const auto& s : series_)
      for (size_t i = 0; i < s.x.size(); ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
        x0 = std::min(x0, s.x[i]), x1 = std::max(x1, s.x[i]);
        y0 = std::min(y0, s.y[i]), y1 = std::max(y1, s.y[i]);
      }
    if (x0 > x1) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
    auto pad = [](double& a, double& b) {
      double span = b - a;
      if (span <= 0) span = std::max(1e-3, std::abs(a) * 0.1);
      a -= 0.05 * span, b += 0.05 * span;
    };
    pad(x0, x1), pad(y0, y1);
    plot_ = cv::Rect(roi_.x + 90, roi_.y + 40, roi_.width - 110, roi_.height - 95);
    if (equal_) {
      const double sx = (x1 - x0) / plot_.width, sy = (y1 - y0) / plot_.height, s = std::max(sx, sy);
      const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
      x0 = cx - 0.5 * s * plot_.width, x1 = cx + 0.5 * s * plot_.width;
      y0 = cy - 0.5 * s * plot_.height, y1 = cy + 0.5 * s * plot_.height;
    }
    x0_ = x0, x1_ = x1, y0_ = y0, y1_ = y1;
    const cv::Scalar black(0, 0, 0), grid(225, 225, 225);
    const int font = cv::FONT_HERSHEY_SIMPLEX;
    // Grid and tick labels.
    const double xs = NiceStep(x1 - x0, 8), ys = NiceStep(y1 - y0, 6);
    for (double v = std::ceil(x0 / xs) * xs; v <= x1; v += xs) {
      const int px = Px(v);
      cv::line(img_, {px, plot_.y}, {px, plot_.br().y}, grid, 1);
      const std::string l = TickLabel(v, xs);
      int base;
      const cv::Size ts = cv::getTextSize(l, font, 0.45, 1, &base);
      cv::putText(img_, l, {px - ts.width / 2, plot_.br().y + 20}, font, 0.45, black, 1, cv::LINE_AA);
    }
    for (double v = std::ceil(y0 / ys) * ys; v <= y1; v += ys) {
      const int py = Py(v);
      cv::line(img_, {plot_.x, py}, {plot_.br().x, py}, grid, 1);
      const std::string l = TickLabel(v, ys);
      int base;
      const cv::Size ts = cv::getTextSize(l, font, 0.45, 1, &base);
      cv::putText(img_, l, {plot_.x - ts.width - 6, py + ts.height / 2}, font, 0.45, black, 1, cv::LINE_AA);
    }
    cv::rectangle(img_, plot_, black, 1);
    // Data, clipped to the plot area.
    cv::Mat sub = img_(plot_);
    for (const auto& s : series_) {
      std::vector<cv::Point> pts;
      auto flush = [&] {
        if (pts.size() >= 2) cv::polylines(sub, pts, false, s.color, s.thickness, cv::LINE_AA);
        pts.clear();
      };
      for (size_t i = 0; i < s.x.size(); ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
          flush();
          continue;
        }
        pts.emplace_back(Px(s.x[i]) - plot_.x, Py(s.y[i]) - plot_.y);
      }
      flush();
    }
    // Labels, title, legend.
    int base;
    cv::Size ts = cv::getTextSize(title_, font, 0.6, 1, &base);
    cv::putText(img_, title_, {plot_.x + (plot_.width - ts.width) / 2, roi_.y + 25}, font, 0.6, black, 1, cv::LINE_AA);
    ts = cv::getTextSize(xl_, font, 0.5, 1, &base);
    cv::putText(img_, xl_, {plot_.x + (plot_.width - ts.width) / 2, plot_.br().y + 45}, font, 0.5, black, 1,
                cv::LINE_AA);
    cv::putText(img_, yl_, {roi_.x + 5, plot_.y - 8}, font, 0.5, black, 1, cv::LINE_AA);
    int ly = plot_.y + 20;
    for (const auto& s : series_) {
      if (s.name.empty()) continue;
      ts = cv::getTextSize(s.name, font, 0.45, 1, &base);
      const int lx = plot_.br().x - ts.width - 50;
      cv::line(img_, {lx, ly - 4}, {lx + 30, ly - 4}, s.color, 2, cv::LINE_AA);
      cv::putText(img_, s.name, {lx + 36, ly}, font, 0.45, black, 1, cv::LINE_AA);
      ly += 20;
    }
  }

 private:
  int Px(double v) const { return plot_.x + static_cast<int>(std::lround((v - x0_) / (x1_ - x0_) * plot_.width)); }
  int Py(double v) const {
    return plot_.br().y - static_cast<int>(std::lround((v - y0_) / (y1_ - y0_) * plot_.height));
  }

  cv::Mat img_;
  cv::Rect roi_, plot_;
  std::string title_, xl_, yl_;
  std::vector<Series> series_;
  bool equal_ = false;
  double x0_ = 0, x1_ = 1, y0_ = 0, y1_ = 1;
};

const cv::Scalar kRefColor(60, 60, 60);   // dark grey (BGR)
const cv::Scalar kEstColor(30, 90, 230);  // orange-red
const cv::Scalar kCircleColor(200, 140, 30);

void Save(const std::filesystem::path& path, const cv::Mat& img, std::vector<std::filesystem::path>* out) {
  bool ok = false;
  try {
    ok = cv::imwrite(path.string(), img);
  } catch (const cv::Exception& e) {
    throw CantCreateError("cannot write plot " + path.string() + ": " + e.what());
  }
  if (!ok) throw CantCreateError("cannot write plot " + path.string());
  out->push_back(path);
}

// Kasa least-squares circle fit; returns false when degenerate.
bool FitCircleCenter(const PoseTrack& t, double* cx, double* cy) {
  if (t.size() < 3) return false;
  Eigen::MatrixXd A(static_cast<Eigen::Index>(t.size()), 3);
  Eigen::VectorXd b(static_cast<Eigen::Index>(t.size()));
  for (size_t i = 0; i < t.size(); ++i) {
    const auto p = t.Position(i);
    const auto r = static_cast<Eigen::Index>(i);
    A(r, 0) = 2 * p.x(), A(r, 1) = 2 * p.y(), A(r, 2) = 1;
    b(r) = p.x() * p.x() + p.y() * p.y();
  }
  const Eigen::Vector3d s = A.colPivHouseholderQr().solve(b);
  if (!s.allFinite()) return false;
  *cx = s(0), *cy = s(1);
  return true;
}

}  // namespace

void PlotOptions::Validate() const {
  SERDP_CHECK_ARG(width >= 300 && height >= 300, "plot size must be >= 300x300, got ", width, "x", height);
  SERDP_CHECK_ARG(circle_radius >= 0 && std::isfinite(circle_radius), "circle radius must be >= 0");
}

void PlotOptions::Describe(YamlWriter& y) const {
  y.Field("width", width);
  y.Field("height", height);
  y.Field("circle_radius", circle_radius);
  y.Field("circle_center_given", circle_center_given);
  y.Field("circle_cx", circle_cx);
  y.Field("reference_name", reference_name);
  y.Field("estimate_name", estimate_name);
}

Eigen::Vector3d RollPitchYaw(const Eigen::Matrix3d& R) {
  const double pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  const double roll = std::atan2(R(2, 1), R(2, 2));
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  return {roll, pitch, yaw};
}

std::vector<std::filesystem::path> WriteApePlots(const std::filesystem::path& dir, const ApeResult& result,
                                                 const PlotOptions& options) {
  options.Validate();
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw CantCreateError("cannot create plot folder " + dir.string() + ": " + ec.message());
  const PoseTrack& ref = result.reference;
  const PoseTrack& est = result.estimate;
  const size_t n = ref.size();
  std::vector<double> t(n);
  for (size_t i = 0; i < n; ++i) t[i] = ref.stamps[i] - ref.stamps[0];
  const std::string tlabel = ref.has_stamps ? "t [s]" : "frame";
  std::vector<std::filesystem::path> out;

  // X-Y projection.
  {
    cv::Mat img(options.height, options.width, CV_8UC3, cv::Scalar(255, 255, 255));
    Axes ax(img, {0, 0, options.width, options.height}, "X-Y projection", "x [m]", "y [m]");
    Series r{{}, {}, kRefColor, options.reference_name}, e{{}, {}, kEstColor, options.estimate_name};
    for (size_t i = 0; i < n; ++i) {
      r.x.push_back(ref.Position(i).x()), r.y.push_back(ref.Position(i).y());
      e.x.push_back(est.Position(i).x()), e.y.push_back(est.Position(i).y());
    }
    ax.Add(r);
    ax.Add(e);
    if (options.circle_radius > 0) {
      double cx = options.circle_cx, cy = options.circle_cy;
      if (!options.circle_center_given && !FitCircleCenter(ref, &cx, &cy)) cx = cy = 0;
      char name[64];
      std::snprintf(name, sizeof(name), "r = %.3g m circle", options.circle_radius);
      Series c{{}, {}, kCircleColor, name, 1};
      for (int k = 0; k <= 360; ++k) {
        c.x.push_back(cx + options.circle_radius * std::cos(k * kPi / 180));
        c.y.push_back(cy + options.circle_radius * std::sin(k * kPi / 180));
      }
      ax.Add(c);
    }
    ax.EqualAspect();
    ax.Draw();
    Save(dir / "xy.png", img, &out);
  }

  // Three stacked panels sharing the time axis.
  auto panels = [&](const std::string& file, const char* const names[3], const std::string& unit, auto value_ref,
                    auto value_est, bool two_series) {
    cv::Mat img(options.height, options.width, CV_8UC3, cv::Scalar(255, 255, 255));
    const int h = options.height / 3;
    for (int k = 0; k < 3; ++k) {
      Axes ax(img, {0, k * h, options.width, h}, names[k], tlabel, unit);
      Series r{t, {}, kRefColor, options.reference_name}, e{t, {}, kEstColor, two_series ? options.estimate_name : ""};
      for (size_t i = 0; i < n; ++i) {
        if (two_series) r.y.push_back(value_ref(i)[k]);
        e.y.push_back(value_est(i)[k]);
      }
      if (two_series) ax.Add(r);
      ax.Add(e);
      ax.Draw();
    }
    Save(dir / file, img, &out);
  };
  const char* const xyz[3] = {"x", "y", "z"};
  panels(
      "xyz.png", xyz, "[m]", [&](size_t i) { return Eigen::Vector3d(ref.Position(i)); },
      [&](size_t i) { return Eigen::Vector3d(est.Position(i)); }, true);
  const char* const err[3] = {"x error (estimate - reference)", "y error", "z error"};
  panels(
      "xyz_error.png", err, "[m]", [&](size_t) { return Eigen::Vector3d::Zero().eval(); },
      [&](size_t i) { return Eigen::Vector3d(est.Position(i) - ref.Position(i)); }, false);
  const char* const rpy[3] = {"roll", "pitch", "yaw"};
  // Unwrap angles so a +-180 deg crossing does not draw a spike.
  auto unwrap = [&](const PoseTrack& tr) {
    std::vector<Eigen::Vector3d> a(n);
    for (size_t i = 0; i < n; ++i) {
      a[i] = RollPitchYaw(tr.poses[i].linear()) * 180.0 / kPi;
      if (i > 0)
        for (int k = 0; k < 3; ++k) {
          while (a[i][k] - a[i - 1][k] > 180) a[i][k] -= 360;
          while (a[i][k] - a[i - 1][k] < -180) a[i][k] += 360;
        }
    }
    return a;
  };
  const auto rpy_ref = unwrap(ref), rpy_est = unwrap(est);
  panels(
      "rpy.png", rpy, "[deg]", [&](size_t i) { return rpy_ref[i]; }, [&](size_t i) { return rpy_est[i]; }, true);
  spdlog::debug("wrote {} plots to {}", out.size(), dir.string());
  return out;
}

}  // namespace serdp::eval
