#include "blackmagic/stereo_pairer.h"

#include <spdlog/spdlog.h>

#include "core/error.h"

namespace serdp::blackmagic {

void PairerOptions::Validate() const {
  SERDP_CHECK_ARG(tolerance_ns >= 0, "PairerOptions.tolerance_ns must be >= 0, got ", tolerance_ns);
  SERDP_CHECK_ARG(max_pending >= 1, "PairerOptions.max_pending must be >= 1");
}

StereoPairer::StereoPairer(PairerOptions options) : options_(options) { options_.Validate(); }

std::vector<CaptureSample> StereoPairer::Add(VideoFrame frame) {
  SERDP_CHECK_ARG(frame.camera == 0 || frame.camera == 1, "StereoPairer: camera must be 0 or 1, got ", frame.camera);
  const auto c = static_cast<size_t>(frame.camera);
  std::vector<CaptureSample> out;
  if (have_last_[c] && frame.t <= last_t_[c]) {
    ++stats_.late[c];
    spdlog::debug("stereo pairer: camera {} frame at {} ns is not after the previous one ({} ns), counted late",
                  frame.camera, frame.t.ns, last_t_[c].ns);
    return out;
  }
  have_last_[c] = true;
  last_t_[c] = frame.t;
  pending_[c].push_back(std::move(frame));
  Match(&out);
  // Partner missing for too long: give up on the oldest frame.
  for (size_t k = 0; k < 2; ++k) {
    while (pending_[k].size() > options_.max_pending) {
      pending_[k].pop_front();
      ++stats_.unpaired[k];
    }
  }
  return out;
}

void StereoPairer::Match(std::vector<CaptureSample>* out) {
  auto& left = pending_[0];
  auto& right = pending_[1];
  while (!left.empty() && !right.empty()) {
    const int64_t d = left.front().t - right.front().t;
    if (d > options_.tolerance_ns) {
      // Right is too old for this left frame and every later one: it has no partner.
      right.pop_front();
      ++stats_.unpaired[1];
    } else if (-d > options_.tolerance_ns) {
      left.pop_front();
      ++stats_.unpaired[0];
    } else {
      // Within tolerance. If the next right frame is an even closer match, this one is the
      // leftover of a skipped left instant (only possible when tolerance > half a period).
      if (right.size() > 1) {
        const int64_t d2 = left.front().t - right[1].t;
        if (std::abs(d2) < std::abs(d)) {
          right.pop_front();
          ++stats_.unpaired[1];
          continue;
        }
      }
      if (left.size() > 1) {
        const int64_t d2 = left[1].t - right.front().t;
        if (std::abs(d2) < std::abs(d)) {
          left.pop_front();
          ++stats_.unpaired[0];
          continue;
        }
      }
      CaptureSample s;
      s.frames.push_back(std::move(left.front()));
      s.frames.push_back(std::move(right.front()));
      left.pop_front();
      right.pop_front();
      stats_.max_skew_ns = std::max(stats_.max_skew_ns, std::abs(d));
      ++stats_.pairs;
      out->push_back(std::move(s));
    }
  }
}

void StereoPairer::Flush() {
  for (size_t k = 0; k < 2; ++k) {
    stats_.unpaired[k] += static_cast<int64_t>(pending_[k].size());
    pending_[k].clear();
  }
}

}  // namespace serdp::blackmagic
