#include "calib/mov_sequence.h"

#include <spdlog/spdlog.h>

#include <cstdlib>
#include <variant>

#include "calib/sim_dataset.h"
#include "core/error.h"
#include "input/input.h"

namespace serdp::calib {

MovSequence::MovSequence(const std::filesystem::path& path, const SequenceOptions& options)
    : path_(path), options_(options) {
  options_.Validate();
  input::InputOptions io;
  io.stereo = false;  // the left camera
  io.decode = false;
  io.topics = options_.topics;
  auto reader = input::Open(path, io);
  if (reader->cameras() == 0) throw FormatError(path.string() + ": no video track");
  if (!reader->has_pings()) throw FormatError(path.string() + ": no sonar track");
  // Samples arrive in time order: a ping lies between the last left frame seen and the next
  // one, so it is decided when the next left frame (or the end) arrives.
  struct Pending {
    int64_t pts;
    std::shared_ptr<const std::vector<uint8_t>> bytes;
  };
  std::vector<Pending> pending;
  auto offer = [&](int frame, const Pending& p) {
    const int64_t dt = std::llabs(p.pts - left_pts_[static_cast<size_t>(frame)]);
    if (dt > options_.max_pair_dt_ns) {
      ++report_.too_far;
      spdlog::debug("{}: ping at {:.3f} s is {:.1f} ms from the nearest left frame: not paired", path_.string(),
                    p.pts * 1e-9, dt * 1e-6);
      return;
    }
    auto [it, inserted] = pairs_.try_emplace(frame, Pair{p.pts, dt, p.bytes});
    if (!inserted) {
      ++report_.superseded;
      if (dt < it->second.dt) it->second = Pair{p.pts, dt, p.bytes};
    }
  };
  auto settle = [&](bool have_next) {
    const int n = static_cast<int>(left_pts_.size());
    for (const Pending& p : pending) {
      // Candidates: the last frame before the ping (n-2 when a next frame exists, else n-1) and the next.
      const int next = have_next ? n - 1 : -1;
      const int prev = have_next ? n - 2 : n - 1;
      int best = prev;
      if (next >= 0 && (prev < 0 || std::llabs(left_pts_[static_cast<size_t>(next)] - p.pts) <
                                        std::llabs(p.pts - left_pts_[static_cast<size_t>(prev)])))
        best = next;
      if (best < 0) {
        ++report_.too_far;  // no left frame at all
        continue;
      }
      offer(best, p);
    }
    pending.clear();
  };
  while (auto s = reader->Next()) {
    if (auto* v = std::get_if<input::Frame>(&*s)) {
      left_pts_.push_back(v->t.ns);
      settle(true);
    } else {
      const auto& p = std::get<input::Ping>(*s);
      ++report_.pings;
      std::string err;
      if (!p.View(&err)) {
        ++report_.unparsable;
        spdlog::debug("{}: sonar sample {} is not a ping ({})", path_.string(), p.index, err);
        continue;
      }
      pending.push_back({p.t.ns, p.bytes});
    }
  }
  settle(false);
  report_.left_frames = static_cast<int64_t>(left_pts_.size());
  report_.pairs = static_cast<int64_t>(pairs_.size());
  for (const auto& [f, p] : pairs_) report_.worst_pair_dt_ns = std::max(report_.worst_pair_dt_ns, p.dt);
  spdlog::info(
      "{}: {} left frames, {} pings -> {} pairs within {:.1f} ms (worst {:.2f} ms); rejected {} too far, {} "
      "superseded by a nearer ping, {} unparsable",
      path_.string(), report_.left_frames, report_.pings, report_.pairs, options_.max_pair_dt_ns * 1e-6,
      report_.worst_pair_dt_ns * 1e-6, report_.too_far, report_.superseded, report_.unparsable);
}

MovSequence::~MovSequence() = default;

input::InputOptions MovSequence::LeftImages(input::ImageMode mode) const {
  auto o = input::InputOptions::LeftImages(mode);
  o.topics = options_.topics;
  return o;
}

int MovSequence::num_frames() const { return static_cast<int>(left_pts_.size()); }

int64_t MovSequence::frame_time(int frame) const {
  SERDP_CHECK_ARG(frame >= 0 && frame < num_frames(), "frame ", frame, " out of range (", path_.string(), " has ",
                  num_frames(), " left frames)");
  return left_pts_[static_cast<size_t>(frame)];
}

std::vector<int> MovSequence::PairedFrames() const {
  std::vector<int> v;
  v.reserve(pairs_.size());
  for (const auto& kv : pairs_) v.push_back(kv.first);
  return v;
}

void MovSequence::ForEachPairedFrame(const std::function<void(int, const cv::Mat&)>& fn) const {
  if (pairs_.empty()) return;
  auto reader = input::Open(path_, LeftImages(input::ImageMode::kGrey));
  const int last = pairs_.rbegin()->first;
  while (auto s = reader->Next()) {
    const auto* v = std::get_if<input::Frame>(&*s);
    if (!v) continue;
    const int frame = static_cast<int>(v->index);
    if (pairs_.count(frame)) fn(frame, v->left);
    if (frame >= last) break;
  }
}

cv::Mat MovSequence::LeftImage(int frame) const {
  const int64_t t = frame_time(frame);
  auto reader = input::Open(path_, LeftImages(input::ImageMode::kBgr));
  reader->Seek(Timestamp(t));
  while (auto s = reader->Next()) {
    const auto* v = std::get_if<input::Frame>(&*s);
    if (!v) continue;
    if (v->index == frame) return v->left.clone();
    if (v->index > frame) break;
  }
  throw FormatError(detail::Concat(path_.string(), ": cannot decode left frame ", frame));
}

SonarImage MovSequence::PingForFrame(int frame) const {
  const auto it = pairs_.find(frame);
  SERDP_CHECK_ARG(it != pairs_.end(), "frame ", frame, " of ", path_.string(), " has no sonar ping within ",
                  options_.max_pair_dt_ns * 1e-6, " ms");
  return SonarImageFromPing(oculus::PingView(it->second.bytes));
}

}  // namespace serdp::calib
