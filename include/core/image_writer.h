#pragma once
// The one image-writer pool: encodes and writes images (PNG, TIFF...) on background threads so
// the producer (decoder, renderer) keeps going. A failed write (cv::imwrite returning false or
// throwing) is never swallowed: it stops the pool and reaches the caller as IoError from the
// next Write() or from Finish().
#include <filesystem>
#include <memory>
#include <vector>

namespace cv {
class Mat;
}

namespace serdp {

class ImageWriterPool {
 public:
  // threads <= 0: one per hardware thread. params: cv::imwrite parameters (e.g.
  // {cv::IMWRITE_PNG_COMPRESSION, 1}). queue_depth: images waiting at most (Write blocks beyond).
  ImageWriterPool(int threads, std::vector<int> params, size_t queue_depth = 16);
  // Joins the threads; an unreported failure is logged, not thrown.
  ~ImageWriterPool();
  ImageWriterPool(const ImageWriterPool&) = delete;
  ImageWriterPool& operator=(const ImageWriterPool&) = delete;

  // Queues one image (shares its pixels; do not modify them afterwards). IoError when an
  // earlier write failed.
  void Write(std::filesystem::path path, const cv::Mat& image);
  // IoError when a write has failed so far (a producer loop can stop early).
  void Check();
  // Writes what is queued, joins the threads; IoError with the first failure. Idempotent.
  void Finish();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace serdp
