#pragma once
// A small progress bar on stderr: drawn only when stderr is a terminal (and not quiet),
// redrawn at most ~10 times per second; otherwise silent.
#include <chrono>
#include <cstdint>
#include <string>

namespace serdp {

class ProgressBar {
 public:
  ProgressBar(int64_t total, std::string label, bool quiet = false);
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  void Update(int64_t done);
  void Finish();

 private:
  void Draw(bool force);
  int64_t total_;
  int64_t done_ = 0;
  std::string label_;
  bool enabled_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace serdp
