#pragma once
// Calls a reader on its own thread, up to `depth` items ahead of the consumer (e.g. image
// decoding off lsd_slam_cli --realtime's tracking path, as a camera driver delivers decoded
// frames). Order is kept; an exception in the reader is rethrown from Next(). With `limit` > 0
// the reader is called for at most `limit` items (a consumer that stops at N never makes the
// source read past N: its counts cover what was consumed).
#include <pthread.h>

#include <cstdint>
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
  ReadAhead(std::function<std::optional<T>()> read, size_t depth, int64_t limit = 0) : queue_(depth) {
    thread_ = std::thread([this, read = std::move(read), limit] {
      pthread_setname_np(pthread_self(), "read-ahead");  // per-thread CPU in /proc/PID/task
      try {
        for (int64_t n = 0; limit <= 0 || n < limit; ++n) {
          auto item = read();
          if (!item || !queue_.Push(std::move(*item))) break;  // the end, or stopped by the consumer
        }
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
  // Items read and waiting (a real-time consumer skips a late item only for a newer one).
  size_t ready() const { return queue_.size(); }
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
