#include "sim/camera_renderer.h"

#include <tbb/blocked_range.h>

#include <cmath>
#include <vector>

#include "core/error.h"
#include "core/yaml.h"
#include "parallel.h"
#include "sim/texture.h"

namespace serdp::sim {
namespace {

uint64_t SplitMix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// Approximately standard-normal from one 64-bit hash (sum of four 16-bit uniforms).
double HashGauss(uint64_t h) {
  double s = 0;
  for (int i = 0; i < 4; ++i) s += static_cast<double>((h >> (16 * i)) & 0xffff) * (1.0 / 65536.0);
  return (s - 2.0) * 1.7320508075688772;
}

}  // namespace

void StereoRigOptions::Validate() const {
  SERDP_CHECK_ARG(width >= 16 && height >= 16 && width <= 8192 && height <= 8192,
                  "camera size must be between 16 and 8192 pixels, got ", width, "x", height);
  SERDP_CHECK_ARG(focal_px >= 0, "focal_px must be >= 0 (0 = default), got ", focal_px);
  SERDP_CHECK_ARG(baseline > 0 && baseline < 5, "baseline must be in (0, 5) m, got ", baseline);
  SERDP_CHECK_ARG(fps > 0 && fps <= 1000, "fps must be in (0, 1000], got ", fps);
  SERDP_CHECK_ARG(turbidity >= 0 && turbidity <= 20, "turbidity must be in [0, 20] 1/m, got ", turbidity);
  SERDP_CHECK_ARG(backscatter >= 0 && backscatter <= 1, "backscatter must be in [0, 1], got ", backscatter);
  SERDP_CHECK_ARG(read_noise >= 0 && shot_noise >= 0 && gain_jitter >= 0, "noise levels must be >= 0");
  SERDP_CHECK_ARG(exposure_time >= 0 && exposure_time < 1, "exposure_time must be in [0, 1) s, got ", exposure_time);
  SERDP_CHECK_ARG(blur_samples >= 1 && blur_samples <= 64, "blur_samples must be in [1, 64], got ", blur_samples);
  SERDP_CHECK_ARG(exposure > 0 && light_power >= 0, "exposure must be > 0 and light_power >= 0");
}

void StereoRigOptions::Describe(YamlWriter& y) const {
  y.Field("width", width);
  y.Field("height", height);
  y.Field("focal_px", focal_px);
  y.Field("baseline", baseline);
  y.Field("dist", std::vector<double>(dist.begin(), dist.end()));
  y.Field("fps", fps);
  y.Field("light_power", light_power);
  y.Field("light_spread", light_spread);
  y.Field("ambient", ambient);
  y.Field("exposure", exposure);
  y.Field("gain_jitter", gain_jitter);
  y.Field("read_noise", read_noise);
  y.Field("shot_noise", shot_noise);
  y.Field("exposure_time", exposure_time);
  y.Field("blur_samples", blur_samples);
  y.Field("turbidity", turbidity);
  y.Field("backscatter", backscatter);
  y.Field("max_distance", max_distance);
}

CameraIntrinsics StereoRigOptions::Intrinsics() const {
  CameraIntrinsics c;
  c.width = width;
  c.height = height;
  c.fx = c.fy = focal_px > 0 ? focal_px : 0.85 * width;
  c.cx = (width - 1) / 2.0;
  c.cy = (height - 1) / 2.0;
  c.dist = dist;
  return c;
}

StereoCalibration StereoRigOptions::Calibration() const {
  StereoCalibration s;
  s.left = s.right = Intrinsics();
  s.R = Eigen::Matrix3d::Identity();
  s.T = Eigen::Vector3d(-baseline, 0, 0);
  return s;
}

struct StereoRenderer::Impl {
  const Scene& scene;
  StereoRigOptions opt;
  StereoCalibration calib;
  std::vector<Eigen::Vector3f> rays;        // unit ray per pixel (camera frame); same for both cameras
  std::vector<Eigen::Vector3d> lights_cam;  // in the left camera frame

  Impl(const Scene& s, const StereoRigOptions& o) : scene(s), opt(o) {
    opt.Validate();
    calib = opt.Calibration();
    const CameraIntrinsics& k = calib.left;
    rays.resize(static_cast<size_t>(opt.width) * opt.height);
    detail::ParallelFor(0, opt.height, [&](int y) {
      for (int x = 0; x < opt.width; ++x) {
        const Eigen::Vector3d r = k.Unproject(Eigen::Vector2d(x, y)).normalized();
        rays[static_cast<size_t>(y) * opt.width + x] = r.cast<float>();
      }
    });
    for (double sg : {-1.0, 1.0}) lights_cam.emplace_back(opt.baseline / 2 + sg * opt.light_spread, 0.05, 0.0);
  }

  void RenderRows(const Eigen::Isometry3d& world_from_cam, const Eigen::Isometry3d& world_from_left, int y0, int y1,
                  float* radiance, float* depth) const {
    const Eigen::Matrix3d R = world_from_cam.linear();
    const Eigen::Vector3d o = world_from_cam.translation();
    std::array<Eigen::Vector3d, 2> lights;
    const Eigen::Vector3d light_axis = world_from_left.linear().col(2);
    for (int i = 0; i < 2; ++i) lights[i] = world_from_left * lights_cam[i];
    const double inv_f = 1.0 / calib.left.fx;
    const double c = opt.turbidity;
    for (int y = y0; y < y1; ++y) {
      for (int x = 0; x < opt.width; ++x) {
        const size_t idx = static_cast<size_t>(y) * opt.width + x;
        const Eigen::Vector3f& rc = rays[idx];
        Ray ray{o, R * rc.cast<double>()};
        Hit hit;
        float rad = 0, z = 0;
        if (scene.Intersect(ray, opt.max_distance, &hit)) {
          const Eigen::Vector3d p = ray.o + hit.t * ray.d;
          const double cos_view = std::max(0.2, -hit.n.dot(ray.d));
          const double footprint = hit.t * inv_f / cos_view;
          const double albedo = scene.Albedo(ray, hit, footprint);
          double irr = opt.ambient;
          for (const Eigen::Vector3d& lp : lights) {
            Eigen::Vector3d l = lp - p;
            const double d2 = l.squaredNorm();
            const double dl = std::sqrt(d2);
            l /= dl;
            const double lambert = hit.n.dot(l);
            if (lambert <= 0) continue;
            const double spot = std::max(0.0, -l.dot(light_axis));  // beam pattern of the light
            double e = opt.light_power * lambert * spot * spot / d2;
            if (c > 0) e *= std::exp(-c * dl);
            irr += e;
          }
          double v = albedo * irr;
          if (c > 0) {
            const double tr = std::exp(-c * hit.t);
            v = v * tr + opt.backscatter * (1 - tr);
          }
          rad = static_cast<float>(v);
          z = static_cast<float>(hit.t * rc.z());
        } else if (c > 0) {
          rad = static_cast<float>(opt.backscatter);
        }
        radiance[idx] = rad;
        if (depth) depth[idx] = z;
      }
    }
  }

  void RenderLinear(const Eigen::Isometry3d& world_from_left, int camera, cv::Mat* radiance, cv::Mat* depth,
                    bool parallel) const {
    Eigen::Isometry3d world_from_cam = world_from_left;
    if (camera == 1) {
      Eigen::Isometry3d right_from_left = Eigen::Isometry3d::Identity();
      right_from_left.linear() = calib.R;
      right_from_left.translation() = calib.T;
      world_from_cam = world_from_left * right_from_left.inverse();
    }
    radiance->create(opt.height, opt.width, CV_32F);
    if (depth) depth->create(opt.height, opt.width, CV_32F);
    float* rp = radiance->ptr<float>();
    float* dp = depth ? depth->ptr<float>() : nullptr;
    if (parallel) {
      detail::ParallelFor(tbb::blocked_range<int>(0, opt.height, 8), [&](const tbb::blocked_range<int>& r) {
        RenderRows(world_from_cam, world_from_left, r.begin(), r.end(), rp, dp);
      });
    } else {
      RenderRows(world_from_cam, world_from_left, 0, opt.height, rp, dp);
    }
  }

  void Quantize(const cv::Mat& radiance, uint64_t key, double gain, bool parallel, cv::Mat* out) const {
    out->create(radiance.rows, radiance.cols, CV_8U);
    auto rows = [&](int y0, int y1) {
      for (int y = y0; y < y1; ++y) {
        const float* in = radiance.ptr<float>(y);
        uint8_t* o = out->ptr<uint8_t>(y);
        for (int x = 0; x < radiance.cols; ++x) {
          const double level = 255.0 * gain * in[x];
          const double sigma = std::sqrt(opt.read_noise * opt.read_noise + opt.shot_noise * std::max(0.0, level));
          const double n = sigma > 0 ? sigma * HashGauss(SplitMix(key ^ (static_cast<uint64_t>(y) << 20 | x))) : 0;
          o[x] = static_cast<uint8_t>(std::clamp(std::lround(level + n), 0L, 255L));
        }
      }
    };
    if (parallel) {
      detail::ParallelFor(tbb::blocked_range<int>(0, radiance.rows, 16),
                          [&](const tbb::blocked_range<int>& r) { rows(r.begin(), r.end()); });
    } else {
      rows(0, radiance.rows);
    }
  }
};

StereoRenderer::StereoRenderer(const Scene& scene, const StereoRigOptions& options)
    : impl_(std::make_unique<Impl>(scene, options)) {}

StereoRenderer::~StereoRenderer() = default;

const StereoRigOptions& StereoRenderer::options() const { return impl_->opt; }
const StereoCalibration& StereoRenderer::calibration() const { return impl_->calib; }

void StereoRenderer::RenderLinear(const Eigen::Isometry3d& world_from_left, int camera, cv::Mat* radiance,
                                  cv::Mat* depth, bool parallel) const {
  SERDP_CHECK_ARG(camera == 0 || camera == 1, "camera must be 0 (left) or 1 (right)");
  impl_->RenderLinear(world_from_left, camera, radiance, depth, parallel);
}

StereoFrame StereoRenderer::Render(const Motion& motion, double t, uint64_t seed, int64_t index, bool parallel) const {
  const Impl& im = *impl_;
  StereoFrame f;
  f.index = index;
  f.sim_time = t;
  f.world_from_left = motion.WorldFromHead(t);
  const uint64_t frame_key = SplitMix(seed * 0x100000001B3ull + static_cast<uint64_t>(index));
  const double gain = im.opt.exposure * (1 + im.opt.gain_jitter * HashGauss(SplitMix(frame_key ^ 0xABCDEFull)));
  const bool blur = im.opt.exposure_time > 0 && im.opt.blur_samples > 1;
  for (int cam = 0; cam < 2; ++cam) {
    cv::Mat radiance;
    cv::Mat* depth = cam == 0 ? &f.depth : nullptr;
    if (!blur) {
      im.RenderLinear(f.world_from_left, cam, &radiance, depth, parallel);
    } else {
      // Average sub-frames across the shutter; depth from the central pose.
      const int n = im.opt.blur_samples;
      cv::Mat acc, sub;
      for (int k = 0; k < n; ++k) {
        const double ts = t + (static_cast<double>(k) / (n - 1) - 0.5) * im.opt.exposure_time;
        im.RenderLinear(motion.WorldFromHead(ts), cam, &sub, nullptr, parallel);
        if (acc.empty()) {
          acc = sub.clone();
        } else {
          acc += sub;
        }
      }
      radiance = acc / n;
      if (depth) {
        cv::Mat tmp;
        im.RenderLinear(f.world_from_left, cam, &tmp, depth, parallel);
      }
    }
    im.Quantize(radiance, SplitMix(frame_key + 0x51ull * (cam + 1)), gain, parallel, cam == 0 ? &f.left : &f.right);
  }
  // Rectified disparity fx * B / Z.
  f.disparity.create(f.depth.size(), CV_32F);
  const double fb = im.calib.left.fx * im.opt.baseline;
  for (int y = 0; y < f.depth.rows; ++y) {
    const float* d = f.depth.ptr<float>(y);
    float* o = f.disparity.ptr<float>(y);
    for (int x = 0; x < f.depth.cols; ++x) o[x] = d[x] > 0 ? static_cast<float>(fb / d[x]) : 0.0f;
  }
  return f;
}

}  // namespace serdp::sim
