#pragma once
// Reads cheap records (a timestamp and what to decode: file paths, encoded packets) on its own
// thread, up to `depth` ahead of the consumer, and decodes only the records the consumer takes
// (lsd_slam_cli --realtime: a pair skipped as stale is never decoded). The consumer looks at the
// oldest waiting record (Front), then Skip()s it or Take()s it decoded. Decoding happens on the
// reader thread ahead of need -- every record in order (kAll, offline), or in kOnRequest the one
// record Prefetch() names (the one the consumer expects to want next) -- or on the consumer's
// thread when a taken record was not decoded ahead. Record needs a `double timestamp`.
//
// `decode` returns nullopt for a record that cannot be decoded (the decoder counts it, e.g.
// Input::bad_frames); such a record is never handed out: Front() moves past it, Take() returns
// nullopt. With `limit` > 0 at most `limit` records that decode (or are skipped) are read: a
// consumer stopping at N never makes the source read past N (--max-frames). An exception in
// `read` is rethrown from Front() after the records read before it; one in `decode` from Take().
#include <pthread.h>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>

#include "core/error.h"

namespace serdp {

template <typename Record, typename Item>
class DecodeAhead {
 public:
  enum class Mode { kAll, kOnRequest };
  struct Stats {
    int64_t decoded = 0;  // decode calls (ahead + on demand)
    int64_t ahead = 0;    // of those, on the reader thread
    int64_t unused = 0;   // decoded ahead, then skipped (the only wasted decodes)
    int64_t failed = 0;   // decode returned nullopt
    double wait_s = 0;    // the consumer's time in Skip/Take waiting for a decode ahead
  };

  DecodeAhead(std::function<std::optional<Record>()> read, std::function<std::optional<Item>(const Record&)> decode,
              size_t depth, int64_t limit, Mode mode)
      : read_(std::move(read)), decode_(std::move(decode)), depth_(depth), limit_(limit), mode_(mode) {
    SERDP_CHECK_ARG(depth > 0, "DecodeAhead depth must be > 0");
    thread_ = std::thread([this] { Run(); });
  }
  ~DecodeAhead() { Stop(); }
  DecodeAhead(const DecodeAhead&) = delete;
  DecodeAhead& operator=(const DecodeAhead&) = delete;

  // The oldest waiting record, nullptr at the end (or after Stop). Valid until Skip/Take.
  const Record* Front() {
    std::unique_lock lock(mutex_);
    Entry* e = WaitFront(lock);
    return e ? &e->record : nullptr;
  }
  // Records waiting behind Front() (a real-time consumer skips a late record only for a newer one).
  size_t ready() const {
    std::lock_guard lock(mutex_);
    return entries_.empty() ? 0 : entries_.size() - 1;
  }
  // Drops the front record; it is decoded only if the reader thread had already started on it.
  void Skip() {
    std::unique_lock lock(mutex_);
    Entry* e = WaitFront(lock);
    if (!e) return;
    WaitDecoded(lock, *e);
    if (e->state == State::kDecoded) ++stats_.unused;
    Pop();
  }
  // The front record decoded (waits for the reader thread's decode of it, or decodes it here);
  // nullopt at the end or when it cannot be decoded.
  std::optional<Item> Take() {
    std::unique_lock lock(mutex_);
    Entry* e = WaitFront(lock);
    if (!e) return std::nullopt;
    WaitDecoded(lock, *e);
    if (e->state == State::kEncoded) {
      e->state = State::kDecoding;  // claimed: the reader thread leaves it alone
      lock.unlock();
      DecodeEntry(*e, false);
      lock.lock();
    }
    std::optional<Item> item = std::move(e->item);
    const std::exception_ptr error = e->error;
    request_.reset();  // a request names the next record taken: this one
    Pop();
    if (error) std::rethrow_exception(error);
    return item;
  }
  // kOnRequest: have the reader thread decode the record the consumer will want at `t` (same
  // clock as Record::timestamp): the newest waiting one with timestamp <= t, else the oldest.
  // One record per request; the next Take() ends the request.
  void Prefetch(double t) {
    std::lock_guard lock(mutex_);
    request_ = t;
    changed_.notify_all();
  }
  // True when the front record is decoded (or being decoded ahead) and no record behind it is:
  // a real-time consumer may take it a little late rather than decode a newer one itself.
  bool FrontIsNewestDecoded() const {
    std::lock_guard lock(mutex_);
    if (entries_.empty() || !Decoded(entries_[0])) return false;
    for (size_t i = 1; i < entries_.size(); ++i)
      if (Decoded(entries_[i])) return false;
    return true;
  }
  Stats stats() const {
    std::lock_guard lock(mutex_);
    return stats_;
  }
  // Stops the reader and joins it: afterwards the reader's source may be used again.
  void Stop() {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
      changed_.notify_all();
    }
    if (thread_.joinable()) thread_.join();
  }

 private:
  enum class State { kEncoded, kDecoding, kDecoded, kFailed };
  struct Entry {
    Record record;
    State state = State::kEncoded;
    std::optional<Item> item;
    std::exception_ptr error;
  };

  void WaitDecoded(std::unique_lock<std::mutex>& lock, Entry& e) {
    if (e.state != State::kDecoding) return;
    const auto start = std::chrono::steady_clock::now();
    changed_.wait(lock, [&] { return e.state != State::kDecoding; });
    stats_.wait_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  static bool Decoded(const Entry& e) { return e.state == State::kDecoding || e.state == State::kDecoded; }
  // Front entry, moving past records that failed to decode ahead; nullptr at the end.
  Entry* WaitFront(std::unique_lock<std::mutex>& lock) {
    for (;;) {
      changed_.wait(lock, [&] { return !entries_.empty() || ended_ || stop_ || LimitReached(); });
      if (entries_.empty()) {
        if (error_ && !stop_) std::rethrow_exception(error_);
        return nullptr;
      }
      Entry& e = entries_.front();
      if (e.state == State::kFailed && !e.error) {
        Pop();
        continue;
      }
      return &e;
    }
  }
  void Pop() {
    entries_.pop_front();
    changed_.notify_all();
  }
  // Called without the lock on an entry in kDecoding, which only its decoder touches.
  void DecodeEntry(Entry& e, bool ahead) {
    std::optional<Item> item;
    std::exception_ptr error;
    try {
      item = decode_(e.record);
    } catch (...) {
      error = std::current_exception();
    }
    std::lock_guard lock(mutex_);
    ++stats_.decoded;
    if (ahead) ++stats_.ahead;
    if (!item) ++stats_.failed;
    e.item = std::move(item);
    e.error = error;
    e.state = e.item ? State::kDecoded : State::kFailed;
    changed_.notify_all();
  }
  // Records that decode (or may) reached the limit; failed ones make room for more.
  bool LimitReached() const { return limit_ > 0 && records_ - stats_.failed >= limit_; }
  bool CanRead() const { return !ended_ && entries_.size() < depth_ && !LimitReached(); }
  // The entry the reader thread should decode now, or nullptr.
  Entry* Candidate() {
    if (mode_ == Mode::kAll) {
      for (Entry& e : entries_)
        if (e.state == State::kEncoded) return &e;
      return nullptr;
    }
    if (!request_ || entries_.empty()) return nullptr;
    Entry* pick = &entries_.front();
    for (Entry& e : entries_)
      if (e.record.timestamp <= *request_) pick = &e;
    request_.reset();  // one decode per request: a guess that misses costs one decode, not a stream
    return pick->state == State::kEncoded ? pick : nullptr;
  }
  void Run() {
    pthread_setname_np(pthread_self(), "read-ahead");  // per-thread CPU in /proc/PID/task
    std::unique_lock lock(mutex_);
    for (;;) {
      // Reading is cheap and comes first: a request is answered with the window filled.
      changed_.wait(lock, [&] { return stop_ || CanRead() || HasCandidate(); });
      if (stop_) break;
      if (CanRead()) {
        lock.unlock();
        std::optional<Record> r;
        std::exception_ptr error;
        try {
          r = read_();
        } catch (...) {
          error = std::current_exception();
        }
        lock.lock();
        if (r) {
          entries_.push_back(Entry{std::move(*r), State::kEncoded, std::nullopt, nullptr});
          ++records_;
        } else {
          ended_ = true;
          error_ = error;
        }
        changed_.notify_all();
        continue;
      }
      if (Entry* e = Candidate()) {
        e->state = State::kDecoding;
        lock.unlock();
        DecodeEntry(*e, true);
        lock.lock();
      }
    }
    ended_ = true;
    changed_.notify_all();
  }
  bool HasCandidate() const {
    if (mode_ == Mode::kOnRequest) return request_.has_value() && !entries_.empty();
    for (const Entry& e : entries_)
      if (e.state == State::kEncoded) return true;
    return false;
  }

  std::function<std::optional<Record>()> read_;
  std::function<std::optional<Item>(const Record&)> decode_;
  const size_t depth_;
  const int64_t limit_;
  const Mode mode_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<Entry> entries_;
  // kOnRequest starts with a request for the oldest record (the first one is always taken).
  std::optional<double> request_ = -std::numeric_limits<double>::infinity();
  Stats stats_;
  int64_t records_ = 0;  // records read
  bool ended_ = false, stop_ = false;
  std::exception_ptr error_;
  std::thread thread_;
};

}  // namespace serdp
