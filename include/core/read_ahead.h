#pragma once
// Calls a reader on its own thread, up to `depth` items ahead of the consumer (e.g. image
// decoding off lsd_slam_cli --realtime's tracking path, as a camera driver delivers decoded
// frames). Order is kept; an exception in the reader is rethrown from Next().
#include <exception>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>

#include "core/bounded_queue.h"

namespace serdp {

template <typename T>
class ReadAhead {
 public:
  ReadAhead(std::function<std::optional<T>()> read, size_t depth) : queue_(depth) {
    thread_ = std::thread([this, read = std::move(read)] {
      try {
        while (auto item = read())
          if (!queue_.Push(std::move(*item))) return;  // stopped by the consumer
      } catch (...) {
        std::lock_guard lock(error_mutex_);
        error_ = std::current_exception();
      }
      queue_.Stop();  // the consumer drains what was read, then sees the end
    });
  }
  ~ReadAhead() { Stop(); }
  ReadAhead(const ReadAhead&) = delete;
  ReadAhead& operator=(const ReadAhead&) = delete;

  // The next item in order; std::nullopt at the end (or after Stop).
  std::optional<T> Next() {
    auto item = queue_.Pop();
    if (!item) {
      std::lock_guard lock(error_mutex_);
      if (error_) std::rethrow_exception(error_);
    }
    return item;
  }
  // Stops the reader and joins it: afterwards the reader's source may be used again.
  void Stop() {
    queue_.Stop();
    if (thread_.joinable()) thread_.join();
  }

 private:
  BoundedQueue<T> queue_;
  std::mutex error_mutex_;
  std::exception_ptr error_;
  std::thread thread_;
};

}  // namespace serdp
