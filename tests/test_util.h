#pragma once
// Helpers shared by all test executables.
#include <sys/types.h>

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/time.h"

namespace serdp::test {

// ../shared/data (or $SERDP_SHARED_DIR/data). Empty path when absent.
std::filesystem::path SharedDataDir();

// True when a missing shared data file must fail the test instead of skipping it:
// SERDP_REQUIRE_SHARED=1 or CI=true in the environment (.ci/run sets the former).
bool SharedRequired();

// The full path of a shared data file, or an empty path when it is missing (and then, when
// SharedRequired(), a test failure). For tests that use real data when present, else synthetic.
std::filesystem::path OptionalSharedFile(const std::string& relpath);

// How much slower than real time a paced test plays its input: 1, or under a sanitizer its
// typical slowdown (ThreadSanitizer 10, AddressSanitizer 2), so a real-time test checks the same
// logic instead of the sanitizer's cost; $SERDP_TEST_TIME_SCALE (> 0) overrides.
double TestTimeScale();

// Skips the current test with a clear message when a shared data file is missing; fails it
// instead under SharedRequired(), so CI cannot go green without the reference data.
#define SERDP_REQUIRE_SHARED(relpath)                                                                                  \
  do {                                                                                                                 \
    if (serdp::test::SharedDataDir().empty() || !std::filesystem::exists(serdp::test::SharedDataDir() / (relpath))) {  \
      if (serdp::test::SharedRequired())                                                                               \
        GTEST_FAIL() << "shared data not found: " << (relpath)                                                         \
                     << " (required: SERDP_REQUIRE_SHARED=1 or CI=true; expected in ../shared/data)";                  \
      GTEST_SKIP() << "shared data not found: " << (relpath) << " (expected in ../shared/data; set SERDP_SHARED_DIR)"; \
    }                                                                                                                  \
  } while (0)

// A fresh, empty directory under the build tree's Testing/tmp, unique per test: named after the
// test's full name (suite.test, with any parameter), NAME only adds a sub-folder, so two tests
// never share (or delete) each other's scratch files under `ctest -j`.
std::filesystem::path TempDir(const std::string& name = "");

// Directory of the built tools (build/bin).
std::filesystem::path ToolDir();

// Runs a shell command, returns its exit status (as from WEXITSTATUS, or 128+signal).
int RunCommand(const std::string& cmd, std::string* output = nullptr);

// Rows of a comma-separated file as strings; blank lines and '#' comment lines skipped.
std::vector<std::vector<std::string>> ReadCsv(const std::filesystem::path& path);
// The whole file (binary); "" when it cannot be read.
std::string ReadAll(const std::filesystem::path& path);
// The number after "key": in a JSON text (the tools' stats.json), NaN when absent.
double JsonNumber(const std::string& json, const std::string& key);

// The calling thread's kernel id (gettid), for WaitUntilBlocked.
pid_t ThreadId();

// Waits until thread `tid` of this process sleeps in a futex wait (a mutex or condition
// variable), read from /proc/self/task/TID. A test calls it before Stop() to prove that Stop()
// wakes a thread that really blocked. False if that did not happen within 30 s.
bool WaitUntilBlocked(pid_t tid);

// A ManualClock that counts how often it was read. A paced reader polls its clock while it
// waits (at least every 1 ms on a test clock), so polls that keep coming after the call began
// prove the reader is waiting, not finished and not yet started.
class CountingClock final : public Clock {
 public:
  explicit CountingClock(Timestamp start = Timestamp(0)) : clock_(start) {}
  Timestamp Now() const override {
    polls_.fetch_add(1);
    return clock_.Now();
  }
  void Advance(int64_t dns) { clock_.Advance(dns); }
  int64_t polls() const { return polls_.load(); }
  // Waits until polls() >= n; false if that did not happen within 30 s.
  bool WaitForPolls(int64_t n) const;

 private:
  ManualClock clock_;
  mutable std::atomic<int64_t> polls_{0};
};

}  // namespace serdp::test
