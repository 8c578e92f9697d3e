#include "core/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace serdp {

ProgressBar::ProgressBar(int64_t total, std::string label, bool quiet)
    : total_(total), label_(std::move(label)), enabled_(!quiet && isatty(fileno(stderr))) {
  start_ = last_draw_ = std::chrono::steady_clock::now();
}

ProgressBar::~ProgressBar() { Finish(); }

void ProgressBar::Update(int64_t done) {
  done_ = done;
  Draw(false);
}

void ProgressBar::Finish() {
  if (finished_) return;
  finished_ = true;
  if (!enabled_) return;
  Draw(true);
  std::fputc('\n', stderr);
}

void ProgressBar::Draw(bool force) {
  if (!enabled_) return;
  auto now = std::chrono::steady_clock::now();
  if (!force && now - last_draw_ < std::chrono::milliseconds(100)) return;
  last_draw_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  constexpr int kWidth = 30;
  if (total_ > 0) {
    const double frac = std::min(1.0, static_cast<double>(done_) / static_cast<double>(total_));
    const int filled = static_cast<int>(frac * kWidth);
    const double eta = frac > 0 ? elapsed * (1 - frac) / frac : 0;
    std::fprintf(stderr, "\r%s [%.*s%*s] %lld/%lld %.0fs eta %.0fs ", label_.c_str(), filled,
                 "##############################", kWidth - filled, "", static_cast<long long>(done_),
                 static_cast<long long>(total_), elapsed, eta);
  } else {
    std::fprintf(stderr, "\r%s %lld %.0fs ", label_.c_str(), static_cast<long long>(done_), elapsed);
  }
  std::fflush(stderr);
}

}  // namespace serdp
