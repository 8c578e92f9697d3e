#pragma once
// One clock for every sample: nanoseconds on a monotonic clock, taken at capture or
// receipt. Components take a Clock& so tests can run or step time deterministically.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <string>

namespace serdp {

// Nanoseconds on the monotonic clock (std::chrono::steady_clock unless a test clock).
struct Timestamp {
  int64_t ns = 0;

  constexpr Timestamp() = default;
  constexpr explicit Timestamp(int64_t nanoseconds) : ns(nanoseconds) {}
  static constexpr Timestamp FromSeconds(double s) { return Timestamp(static_cast<int64_t>(s * 1e9 + (s >= 0 ? 0.5 : -0.5))); }
  constexpr double seconds() const { return static_cast<double>(ns) * 1e-9; }
  constexpr auto operator<=>(const Timestamp&) const = default;
  constexpr Timestamp operator+(int64_t dns) const { return Timestamp(ns + dns); }
  constexpr int64_t operator-(const Timestamp& o) const { return ns - o.ns; }
};

class Clock {
 public:
  virtual ~Clock() = default;
  virtual Timestamp Now() const = 0;
};

// std::chrono::steady_clock. Shared by cameras, sonar client and recorder.
class SteadyClock final : public Clock {
 public:
  Timestamp Now() const override {
    return Timestamp(std::chrono::duration_cast<std::chrono::nanoseconds>(
                         std::chrono::steady_clock::now().time_since_epoch())
                         .count());
  }
  // Process-wide instance.
  static SteadyClock& Instance();
};

// A clock that only moves when told to (tests, deterministic simulation).
class ManualClock final : public Clock {
 public:
  explicit ManualClock(Timestamp start = Timestamp(0)) : now_(start.ns) {}
  Timestamp Now() const override { return Timestamp(now_.load()); }
  void Set(Timestamp t) { now_.store(t.ns); }
  void Advance(int64_t dns) { now_.fetch_add(dns); }

 private:
  std::atomic<int64_t> now_;
};

// Wall-clock time now, as nanoseconds since the Unix epoch (stored once per recording).
int64_t WallClockNowNs();

// "YYYYMMDD_HHMMSS" in local time, for file names like vid_YYYYMMDD_HHMMSS.mov.
std::string LocalTimeStamp();

}  // namespace serdp
