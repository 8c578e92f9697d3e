#include "core/image_writer.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <mutex>
#include <string>
#include <thread>

#include "core/bounded_queue.h"
#include "core/error.h"
#include "core/error_kinds.h"

namespace serdp {

struct ImageWriterPool::Impl {
  struct Job {
    std::filesystem::path path;
    cv::Mat image;
  };
  explicit Impl(size_t depth) : queue(depth) {}
  BoundedQueue<Job> queue;
  std::vector<int> params;
  std::vector<std::thread> threads;
  std::mutex mutex;
  std::string error;
  bool reported = false;

  void Fail(std::string what) {
    std::lock_guard l(mutex);
    if (error.empty()) error = std::move(what);
  }
  void Run() {
    while (auto job = queue.Pop()) {
      try {
        if (!cv::imwrite(job->path.string(), job->image, params)) Fail("cannot write " + job->path.string());
      } catch (const cv::Exception& e) {
        Fail("cannot write " + job->path.string() + ": " + e.what());
      }
      std::lock_guard l(mutex);
      if (!error.empty()) queue.Stop();  // the rest would fail the same way; the caller hears of it
    }
  }
  void Check() {
    std::lock_guard l(mutex);
    if (!error.empty()) {
      reported = true;
      throw WriteError(error);
    }
  }
  void Join() {
    queue.Stop();
    for (auto& t : threads)
      if (t.joinable()) t.join();
    threads.clear();
  }
};

ImageWriterPool::ImageWriterPool(int threads, std::vector<int> params, size_t queue_depth)
    : impl_(std::make_unique<Impl>(std::max<size_t>(1, queue_depth))) {
  impl_->params = std::move(params);
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  for (int i = 0; i < threads; ++i) impl_->threads.emplace_back([this] { impl_->Run(); });
}

ImageWriterPool::~ImageWriterPool() {
  impl_->Join();
  std::lock_guard l(impl_->mutex);
  if (!impl_->error.empty() && !impl_->reported) spdlog::error("image writer: {}", impl_->error);
}

void ImageWriterPool::Write(std::filesystem::path path, const cv::Mat& image) {
  impl_->Check();
  if (!impl_->queue.Push({std::move(path), image})) {
    impl_->Check();
    throw IoError("image writer already finished");
  }
}

void ImageWriterPool::Check() { impl_->Check(); }

void ImageWriterPool::Finish() {
  impl_->Join();
  impl_->Check();
}

}  // namespace serdp
