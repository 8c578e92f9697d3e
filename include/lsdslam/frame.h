#pragma once
// A camera frame: 5-level intensity pyramid, gradients, max-gradient map (semi-dense pixel
// selection), and per-level inverse depth + variance once it is (or was) a keyframe. Optionally
// a second pyramid for the tracking alone (e.g. a pre-blurred image); without one the tracking
// reads the mapping's pyramid (no copy).
// The intensity levels are built in the constructor; a level's gradients and its max-gradient
// map on first access (once, thread-safe): the tracking reads levels 1..3 of most frames and the
// mapping level 0 of a few, so most frames never pay for level 0's gradients. Values are those
// of an eager build. The depth levels are written only by the mapping owner through SetDepth()
// and read through a shared snapshot (DepthLevels).
#include <opencv2/core/mat.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <vector>

#include "lsdslam/camera.h"
#include "lsdslam/lie.h"
#include "lsdslam/options.h"

namespace serdp::lsdslam {

namespace detail {
// Process-wide recycler of large image buffers (upstream's FrameMemory): frames come and go at
// camera rate and fresh pages cost page faults (tens of ms per 640x480 frame on a VM). Bounded:
// buffers beyond the cache limit (128 MiB) are freed. Thread-safe.
std::vector<float> AcquireBuffer(size_t n);
void ReleaseBuffer(std::vector<float>&& buffer) noexcept;
}  // namespace detail

// Row-major float image; its buffer comes from / returns to the recycler.
struct ImageF {
  int width = 0, height = 0;
  std::vector<float> data;

  ImageF() = default;
  ImageF(int w, int h, float v = 0.f) : width(w), height(h), data(detail::AcquireBuffer(static_cast<size_t>(w) * h)) {
    std::fill(data.begin(), data.end(), v);
  }
  ImageF(const ImageF& o) : width(o.width), height(o.height), data(detail::AcquireBuffer(o.data.size())) {
    std::copy(o.data.begin(), o.data.end(), data.begin());
  }
  ImageF(ImageF&& o) noexcept : width(o.width), height(o.height), data(std::move(o.data)) { o.data.clear(); }
  ImageF& operator=(const ImageF& o) {
    if (this == &o) return *this;
    if (data.size() != o.data.size()) {
      detail::ReleaseBuffer(std::move(data));
      data = detail::AcquireBuffer(o.data.size());
    }
    std::copy(o.data.begin(), o.data.end(), data.begin());
    width = o.width;
    height = o.height;
    return *this;
  }
  ImageF& operator=(ImageF&& o) noexcept {
    if (this == &o) return *this;
    detail::ReleaseBuffer(std::move(data));
    data = std::move(o.data);
    o.data.clear();
    width = o.width;
    height = o.height;
    return *this;
  }
  ~ImageF() { detail::ReleaseBuffer(std::move(data)); }

  float& operator()(int x, int y) { return data[static_cast<size_t>(y) * width + x]; }
  float operator()(int x, int y) const { return data[static_cast<size_t>(y) * width + x]; }
  // Bilinear; caller keeps (x, y) inside [0, w-1) x [0, h-1).
  float Interp(float x, float y) const {
    const int ix = static_cast<int>(x), iy = static_cast<int>(y);
    const float dx = x - ix, dy = y - iy;
    const float* p = &data[static_cast<size_t>(iy) * width + ix];
    return (1 - dy) * ((1 - dx) * p[0] + dx * p[1]) + dy * ((1 - dx) * p[width] + dx * p[width + 1]);
  }
};

// Inverse depth per pixel (invalid where var <= 0) at every pyramid level.
struct DepthLevels {
  std::array<ImageF, kPyramidLevels> idepth, var;
  float mean_idepth = 1.f;
  int num_valid0 = 0;  // valid pixels at level 0
};

// Optional external inverse-depth measurements for this frame (e.g. static stereo), in this
// frame's own camera at level-0 resolution. var <= 0 or NaN idepth = no measurement.
struct DepthMeasurementImage {
  ImageF idepth, var;
};

class Frame {
 public:
  // `image` is 8-bit grey (CV_8UC1) or float (CV_32FC1, 0..255) of the camera's size.
  // `tracking_image` (the same, optional): the tracking's own pyramid; empty = share `image`'s.
  Frame(int id, double timestamp, const PinholeCamera& camera, const cv::Mat& image,
        const cv::Mat& tracking_image = cv::Mat());

  int id() const { return id_; }
  double timestamp() const { return timestamp_; }
  const PinholeCamera& camera(int level = 0) const { return cameras_[level]; }
  int width(int level = 0) const { return cameras_[level].width; }
  int height(int level = 0) const { return cameras_[level].height; }
  // The mapping's pyramid: depth refinement, pixel selection, point-cloud intensities.
  const ImageF& image(int level) const { return map_.image(level); }
  const ImageF& gx(int level) const { return map_.gx(level); }
  const ImageF& gy(int level) const { return map_.gy(level); }
  const ImageF& max_gradient(int level) const { return map_.max_grad(level); }
  // The tracking's pyramid: alignment targets and a keyframe's TrackingReference intensities.
  bool has_tracking_pyramid() const { return track_ != nullptr; }
  const ImageF& tracking_image(int level) const { return Tracking().image(level); }
  const ImageF& tracking_gx(int level) const { return Tracking().gx(level); }
  const ImageF& tracking_gy(int level) const { return Tracking().gy(level); }
  const ImageF& tracking_max_gradient(int level) const { return Tracking().max_grad(level); }

  // Depth snapshot (null until the frame became a keyframe). Thread-safe.
  std::shared_ptr<const DepthLevels> depth() const;
  // Builds all levels from level-0 idepth/var (inverse-variance weighted 2x2 means).
  void SetDepth(const ImageF& idepth0, const ImageF& var0);

  // Extension payloads, set before the frame enters the system.
  cv::Mat right_image;           // e.g. for lsdslam/stereo (the mapping's, like `image`)
  cv::Mat right_tracking_image;  // the right view's tracking image (empty = right_image)
  const cv::Mat& right_for_tracking() const {
    return right_tracking_image.empty() ? right_image : right_tracking_image;
  }
  // The rectified right image's pyramid while the frame is tracked (Options::tracking_right_baseline).
  std::shared_ptr<const Frame> right_view;
  std::shared_ptr<const DepthMeasurementImage> measurements;  // fused by the mapping
  // Deferred `measurements` (real time): made on the mapping thread, and only if the mapping
  // uses this frame (SlamSystem::Impl::PrepareForMapping); the tracking path never pays for it.
  std::function<std::shared_ptr<const DepthMeasurementImage>()> measure;

 private:
  // Intensities eager; gradients and max-gradient per level on first access (the flags are the
  // fast path: accessors sit in per-pixel loops).
  class Pyramid {
   public:
    explicit Pyramid(const cv::Mat& image);
    const ImageF& image(int l) const { return image_[l]; }
    const ImageF& gx(int l) const { return Grad(l).gx; }
    const ImageF& gy(int l) const { return Grad(l).gy; }
    const ImageF& max_grad(int l) const {
      Gradients& g = grad_[l];
      if (!g.max_ready.load(std::memory_order_acquire)) BuildMaxGrad(l);
      return g.max_grad;
    }

   private:
    struct Gradients {
      ImageF gx, gy, max_grad;
      std::once_flag grad_once, max_once;
      std::atomic<bool> grad_ready{false}, max_ready{false};
    };
    Gradients& Grad(int l) const {
      Gradients& g = grad_[l];
      if (!g.grad_ready.load(std::memory_order_acquire)) BuildGrad(l);
      return g;
    }
    void BuildGrad(int l) const;
    void BuildMaxGrad(int l) const;

    std::array<ImageF, kPyramidLevels> image_;
    mutable std::array<Gradients, kPyramidLevels> grad_;
  };
  const Pyramid& Tracking() const { return track_ ? *track_ : map_; }

  int id_;
  double timestamp_;
  std::array<PinholeCamera, kPyramidLevels> cameras_;
  Pyramid map_;
  std::unique_ptr<const Pyramid> track_;
  mutable std::mutex depth_mutex_;
  std::shared_ptr<const DepthLevels> depth_;
};

using FramePtr = std::shared_ptr<Frame>;

}  // namespace serdp::lsdslam
