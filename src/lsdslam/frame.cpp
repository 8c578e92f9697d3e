#include "lsdslam/frame.h"

#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace serdp::lsdslam {

void PinholeCamera::Validate(int levels) const {
  SERDP_CHECK_ARG(width > 0 && height > 0, "camera size must be positive, got ", width, "x", height);
  SERDP_CHECK_ARG(fx > 0 && fy > 0, "focal lengths must be positive, got fx=", fx, " fy=", fy);
  const int m = 1 << (levels - 1);
  SERDP_CHECK_ARG(width % m == 0 && height % m == 0, "image size ", width, "x", height, " must be a multiple of ", m,
                  " for ", levels, " pyramid levels");
}

namespace {

void Downsample(const ImageF& in, ImageF* out) {
  *out = ImageF(in.width / 2, in.height / 2);
  for (int y = 0; y < out->height; ++y)
    for (int x = 0; x < out->width; ++x)
      (*out)(x, y) =
          0.25f * (in(2 * x, 2 * y) + in(2 * x + 1, 2 * y) + in(2 * x, 2 * y + 1) + in(2 * x + 1, 2 * y + 1));
}

void Gradients(const ImageF& img, ImageF* gx, ImageF* gy, ImageF* maxg) {
  const int w = img.width, h = img.height;
  *gx = ImageF(w, h);
  *gy = ImageF(w, h);
  ImageF mag(w, h);
  for (int y = 1; y < h - 1; ++y)
    for (int x = 1; x < w - 1; ++x) {
      const float dx = 0.5f * (img(x + 1, y) - img(x - 1, y));
      const float dy = 0.5f * (img(x, y + 1) - img(x, y - 1));
      (*gx)(x, y) = dx;
      (*gy)(x, y) = dy;
      mag(x, y) = std::sqrt(dx * dx + dy * dy);
    }
  // Separable 3x3 max filter.
  ImageF tmp(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 1; x < w - 1; ++x) tmp(x, y) = std::max({mag(x - 1, y), mag(x, y), mag(x + 1, y)});
  *maxg = ImageF(w, h);
  for (int y = 1; y < h - 1; ++y)
    for (int x = 0; x < w; ++x) (*maxg)(x, y) = std::max({tmp(x, y - 1), tmp(x, y), tmp(x, y + 1)});
}

}  // namespace

Frame::Frame(int id, double timestamp, const PinholeCamera& camera, const cv::Mat& image)
    : id_(id), timestamp_(timestamp) {
  camera.Validate(kPyramidLevels);
  SERDP_CHECK_ARG(image.cols == camera.width && image.rows == camera.height, "image is ", image.cols, "x", image.rows,
                  " but the camera is ", camera.width, "x", camera.height);
  SERDP_CHECK_ARG(image.type() == CV_8UC1 || image.type() == CV_32FC1, "image must be CV_8UC1 or CV_32FC1");
  for (int l = 0; l < kPyramidLevels; ++l) cameras_[l] = camera.Level(l);
  image_[0] = ImageF(camera.width, camera.height);
  for (int y = 0; y < camera.height; ++y) {
    float* dst = &image_[0].data[static_cast<size_t>(y) * camera.width];
    if (image.type() == CV_8UC1) {
      const uint8_t* src = image.ptr<uint8_t>(y);
      for (int x = 0; x < camera.width; ++x) dst[x] = src[x];
    } else {
      std::copy_n(image.ptr<float>(y), camera.width, dst);
    }
  }
  for (int l = 1; l < kPyramidLevels; ++l) Downsample(image_[l - 1], &image_[l]);
  for (int l = 0; l < kPyramidLevels; ++l) Gradients(image_[l], &gx_[l], &gy_[l], &max_grad_[l]);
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
