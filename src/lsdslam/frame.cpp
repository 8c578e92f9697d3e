#include "lsdslam/frame.h"

#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>

#include "core/error.h"

namespace serdp::lsdslam {

namespace detail {
namespace {
constexpr size_t kMinPooled = 4096;                    // floats; smaller buffers are cheap to allocate
constexpr size_t kMaxCachedBytes = size_t{128} << 20;  // bound of the recycler

struct BufferPool {
  std::mutex mutex;
  std::map<size_t, std::vector<std::vector<float>>> free;  // by size
  size_t cached_bytes = 0;
};
BufferPool& Pool() {
  static BufferPool* pool = new BufferPool;  // never destroyed: images may outlive static destruction
  return *pool;
}
}  // namespace

std::vector<float> AcquireBuffer(size_t n) {
  if (n >= kMinPooled) {
    BufferPool& p = Pool();
    std::lock_guard lock(p.mutex);
    auto it = p.free.find(n);
    if (it != p.free.end() && !it->second.empty()) {
      std::vector<float> v = std::move(it->second.back());
      it->second.pop_back();
      p.cached_bytes -= v.capacity() * sizeof(float);
      return v;
    }
  }
  return std::vector<float>(n);
}

void ReleaseBuffer(std::vector<float>&& buffer) noexcept {
  if (buffer.size() < kMinPooled || buffer.size() != buffer.capacity()) return;  // freed by the caller's vector
  try {
    BufferPool& p = Pool();
    std::lock_guard lock(p.mutex);
    const size_t bytes = buffer.capacity() * sizeof(float);
    if (p.cached_bytes + bytes > kMaxCachedBytes) return;
    p.free[buffer.size()].push_back(std::move(buffer));
    p.cached_bytes += bytes;
  } catch (...) {
    // Out of memory while caching: the buffer is simply freed.
  }
}
}  // namespace detail

void PinholeCamera::Validate(int levels) const {
  SERDP_CHECK_ARG(width > 0 && height > 0, "camera size must be positive, got ", width, "x", height);
  SERDP_CHECK_ARG(fx > 0 && fy > 0, "focal lengths must be positive, got fx=", fx, " fy=", fy);
  const int m = 1 << (levels - 1);
  SERDP_CHECK_ARG(width % m == 0 && height % m == 0, "image size ", width, "x", height, " must be a multiple of ", m,
                  " for ", levels, " pyramid levels");
}

namespace {

void Downsample(const ImageF& in, ImageF* out) {
  const int w = in.width / 2, h = in.height / 2;
  *out = ImageF(w, h);
  for (int y = 0; y < h; ++y) {
    const float* a = &in.data[static_cast<size_t>(2 * y) * in.width];
    const float* b = a + in.width;
    float* o = &out->data[static_cast<size_t>(y) * w];
    for (int x = 0; x < w; ++x) o[x] = 0.25f * ((a[2 * x] + a[2 * x + 1]) + (b[2 * x] + b[2 * x + 1]));
  }
}

// Central differences / 2 (zero on the border).
void ComputeGradients(const ImageF& img, ImageF* gx, ImageF* gy) {
  const int w = img.width, h = img.height;
  *gx = ImageF(w, h);
  *gy = ImageF(w, h);
  for (int y = 1; y < h - 1; ++y) {
    const size_t o = static_cast<size_t>(y) * w;
    const float* c = &img.data[o];
    const float* up = c - w;
    const float* dn = c + w;
    float* ox = &gx->data[o];
    float* oy = &gy->data[o];
    for (int x = 1; x < w - 1; ++x) {
      ox[x] = 0.5f * (c[x + 1] - c[x - 1]);
      oy[x] = 0.5f * (dn[x] - up[x]);
    }
  }
}

// The gradient magnitude passed through a separable 3x3 max filter (zero on the border
// rows/columns the filter cannot cover).
void MaxGradient(const ImageF& gx, const ImageF& gy, ImageF* maxg) {
  const int w = gx.width, h = gx.height;
  *maxg = ImageF(w, h);
  ImageF tmp_img(w, h);
  std::vector<float>& tmp = tmp_img.data;
  std::vector<float> mag(static_cast<size_t>(w));
  for (int y = 0; y < h; ++y) {
    const float* ox = &gx.data[static_cast<size_t>(y) * w];
    const float* oy = &gy.data[static_cast<size_t>(y) * w];
    for (int x = 0; x < w; ++x) mag[static_cast<size_t>(x)] = std::sqrt(ox[x] * ox[x] + oy[x] * oy[x]);
    float* t = &tmp[static_cast<size_t>(y) * w];
    for (int x = 1; x < w - 1; ++x) t[x] = std::max(std::max(mag[x - 1], mag[x]), mag[x + 1]);
  }
  for (int y = 1; y < h - 1; ++y) {
    const float* t = &tmp[static_cast<size_t>(y) * w];
    float* o = &maxg->data[static_cast<size_t>(y) * w];
    for (int x = 0; x < w; ++x) o[x] = std::max(std::max(t[x - w], t[x]), t[x + w]);
  }
}

void CheckImage(const PinholeCamera& camera, const cv::Mat& image) {
  SERDP_CHECK_ARG(image.cols == camera.width && image.rows == camera.height, "image is ", image.cols, "x", image.rows,
                  " but the camera is ", camera.width, "x", camera.height);
  SERDP_CHECK_ARG(image.type() == CV_8UC1 || image.type() == CV_32FC1, "image must be CV_8UC1 or CV_32FC1");
}

const cv::Mat& Checked(const PinholeCamera& camera, const cv::Mat& image) {
  camera.Validate(kPyramidLevels);
  CheckImage(camera, image);
  return image;
}

}  // namespace

// The image (checked) as level 0, the rest by 2x2 means.
Frame::Pyramid::Pyramid(const cv::Mat& image) {
  const int w = image.cols, h = image.rows;
  image_[0] = ImageF(w, h);
  for (int y = 0; y < h; ++y) {
    float* dst = &image_[0].data[static_cast<size_t>(y) * w];
    if (image.type() == CV_8UC1) {
      const uint8_t* src = image.ptr<uint8_t>(y);
      for (int x = 0; x < w; ++x) dst[x] = src[x];
    } else {
      std::copy_n(image.ptr<float>(y), w, dst);
    }
  }
  for (int l = 1; l < kPyramidLevels; ++l) Downsample(image_[l - 1], &image_[l]);
}

void Frame::Pyramid::BuildGrad(int l) const {
  Gradients& g = grad_[l];
  std::call_once(g.grad_once, [&] {
    ComputeGradients(image_[l], &g.gx, &g.gy);
    g.grad_ready.store(true, std::memory_order_release);
  });
}

void Frame::Pyramid::BuildMaxGrad(int l) const {
  Gradients& g = Grad(l);
  std::call_once(g.max_once, [&] {
    MaxGradient(g.gx, g.gy, &g.max_grad);
    g.max_ready.store(true, std::memory_order_release);
  });
}

Frame::Frame(int id, double timestamp, const PinholeCamera& camera, const cv::Mat& image, const cv::Mat& tracking_image)
    : id_(id), timestamp_(timestamp), map_(Checked(camera, image)) {
  for (int l = 0; l < kPyramidLevels; ++l) cameras_[l] = camera.Level(l);
  if (!tracking_image.empty()) track_ = std::make_unique<const Pyramid>(Checked(camera, tracking_image));
}

std::shared_ptr<const DepthLevels> Frame::depth() const {
  std::lock_guard lock(depth_mutex_);
  return depth_;
}

void Frame::SetDepth(const ImageF& idepth0, const ImageF& var0) {
  auto d = std::make_shared<DepthLevels>();
  d->idepth[0] = idepth0;
  d->var[0] = var0;
  double sum = 0;
  int n = 0;
  for (size_t i = 0; i < var0.data.size(); ++i)
    if (var0.data[i] > 0) {
      sum += idepth0.data[i];
      ++n;
    }
  d->num_valid0 = n;
  d->mean_idepth = n > 0 ? static_cast<float>(sum / n) : 1.f;
  for (int l = 1; l < kPyramidLevels; ++l) {
    const ImageF &id = d->idepth[l - 1], &iv = d->var[l - 1];
    ImageF od(id.width / 2, id.height / 2), ov(id.width / 2, id.height / 2, -1.f);
    for (int y = 0; y < od.height; ++y)
      for (int x = 0; x < od.width; ++x) {
        float info = 0, wsum = 0;
        int cnt = 0;
        for (int k = 0; k < 4; ++k) {
          const int xx = 2 * x + (k & 1), yy = 2 * y + (k >> 1);
          const float v = iv(xx, yy);
          if (v > 0) {
            info += 1.f / v;
            wsum += id(xx, yy) / v;
            ++cnt;
          }
        }
        if (cnt > 0) {
          od(x, y) = wsum / info;
          ov(x, y) = static_cast<float>(cnt) / info;  // harmonic mean: averaging must not shrink it
        }
      }
    d->idepth[l] = std::move(od);
    d->var[l] = std::move(ov);
  }
  std::lock_guard lock(depth_mutex_);
  depth_ = std::move(d);
}

}  // namespace serdp::lsdslam
