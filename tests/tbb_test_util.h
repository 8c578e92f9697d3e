#pragma once
// TBB under ThreadSanitizer. tbb::parallel_for loops join inside the uninstrumented libtbb, so
// TSan reports the caller's later reuse of stack slots a worker read (a false positive of the
// join it cannot see). Tests that target other threads run TBB on the calling thread only
// under TSan; elsewhere TBB stays parallel.
#include <tbb/global_control.h>

#include <optional>

namespace serdp::test {

#if defined(__SANITIZE_THREAD__)
inline constexpr bool kParallelTbb = false;
#else
inline constexpr bool kParallelTbb = true;
#endif

// Keep the result alive for the scope that must run serially.
inline std::optional<tbb::global_control> SerialTbbUnderTsan() {
  std::optional<tbb::global_control> c;
  if (!kParallelTbb) c.emplace(tbb::global_control::max_allowed_parallelism, 1);
  return c;
}

}  // namespace serdp::test
