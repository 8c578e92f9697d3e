// Image folder, EuRoC and video-file sources, and the spec factory.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <condition_variable>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "blackmagic/capture_source.h"
#include "blackmagic/decklink.h"
#include "core/error.h"
#include "core/euroc.h"

namespace serdp::blackmagic {

namespace fs = std::filesystem;

void SourceOptions::Validate() const {
  SERDP_CHECK_ARG(fps >= 0, "SourceOptions.fps must be >= 0, got ", fps);
  SERDP_CHECK_ARG(size.width >= 0 && size.height >= 0, "SourceOptions.size must not be negative");
  SERDP_CHECK_ARG((size.width == 0) == (size.height == 0), "SourceOptions.size: give both width and height");
}

Clock& SourceOptions::GetClock() const { return clock ? *clock : SteadyClock::Instance(); }

namespace {

// Waits until `clock` reaches t, or until stopped. Returns false when stopped.
class Pacer {
 public:
  explicit Pacer(Clock& clock) : clock_(clock) {}

  bool WaitUntil(Timestamp t) {
    std::unique_lock lock(mutex_);
    while (!stopped_) {
      const int64_t left = t - clock_.Now();
      if (left <= 0) return true;
      // A test clock may jump; poll it at 1 ms at most.
      const int64_t step = (&clock_ == &SteadyClock::Instance()) ? left : std::min<int64_t>(left, 1'000'000);
      cv_.wait_for(lock, std::chrono::nanoseconds(step));
    }
    return false;
  }
  void Stop() {
    std::lock_guard lock(mutex_);
    stopped_ = true;
    cv_.notify_all();
  }
  bool stopped() const {
    std::lock_guard lock(mutex_);
    return stopped_;
  }

 private:
  Clock& clock_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  bool stopped_ = false;
};

cv::Mat MaybeResize(cv::Mat img, cv::Size size) {
  if (size.width == 0 || img.empty() || img.size() == size) return img;
  cv::Mat out;
  cv::resize(img, out, size, 0, 0, cv::INTER_AREA);
  return out;
}

// A list of (offset, camera, file) read back in order, optionally paced in real time.
struct SequenceEntry {
  int64_t offset_ns = 0;
  int camera = 0;
  fs::path file;
};

class SequenceSource final : public CaptureSource {
 public:
  SequenceSource(std::string name, std::vector<SequenceEntry> entries, int cameras, double fps,
                 const SourceOptions& options, SourceStats initial_stats)
      : options_(options), clock_(options.GetClock()), pacer_(clock_), entries_(std::move(entries)) {
    info_.name = std::move(name);
    info_.cameras = cameras;
    info_.fps = fps;
    info_.live = false;
    stats_ = std::move(initial_stats);
    SERDP_CHECK_THROW(!entries_.empty(), IoError, info_.name, ": no images found");
    // Probe the first image for size and depth.
    cv::Mat first = cv::imread(entries_.front().file.string(), cv::IMREAD_UNCHANGED);
    SERDP_CHECK_THROW(!first.empty(), IoError, info_.name, ": cannot read image ", entries_.front().file.string());
    info_.size = options.size.width > 0 ? options.size : first.size();
    info_.bit_depth = first.depth() == CV_16U ? 16 : 8;
    // Loop period: last offset plus one frame.
    const int64_t frame_ns = fps > 0 ? static_cast<int64_t>(1e9 / fps) : 33'333'333;
    period_ns_ = entries_.back().offset_ns + frame_ns;
  }

  SourceInfo info() const override { return info_; }

  std::optional<VideoFrame> Read() override {
    while (!pacer_.stopped()) {
      if (next_ == entries_.size()) {
        if (!options_.loop) return std::nullopt;
        next_ = 0;
        loop_offset_ns_ += period_ns_;
      }
      const SequenceEntry& e = entries_[next_++];
      if (!started_) {
        start_ = clock_.Now();
        started_ = true;
      }
      const Timestamp t = start_ + (e.offset_ns + loop_offset_ns_);
      if (options_.realtime && !pacer_.WaitUntil(t)) return std::nullopt;
      cv::Mat img = cv::imread(e.file.string(), cv::IMREAD_UNCHANGED);
      if (img.empty()) {
        Count("read_error");
        spdlog::warn("{}: cannot read {}, frame skipped", info_.name, e.file.string());
        continue;
      }
      VideoFrame f;
      f.t = t;
      f.camera = e.camera;
      f.sequence = sequence_[static_cast<size_t>(e.camera)]++;
      f.image = MaybeResize(img, options_.size);
      std::lock_guard lock(stats_mutex_);
      ++stats_.delivered;
      return f;
    }
    return std::nullopt;
  }

  void Stop() override { pacer_.Stop(); }

  SourceStats stats() const override {
    std::lock_guard lock(stats_mutex_);
    return stats_;
  }

 private:
  void Count(const std::string& reason) {
    std::lock_guard lock(stats_mutex_);
    ++stats_.drops[reason];
  }

  SourceOptions options_;
  Clock& clock_;
  Pacer pacer_;
  SourceInfo info_;
  std::vector<SequenceEntry> entries_;
  size_t next_ = 0;
  bool started_ = false;
  Timestamp start_;
  int64_t loop_offset_ns_ = 0;
  int64_t period_ns_ = 0;
  std::array<int64_t, 2> sequence_{0, 0};
  mutable std::mutex stats_mutex_;
  SourceStats stats_;
};

bool IsImageFile(const fs::path& p) {
  static const std::set<std::string> kExt = {".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".pgm", ".ppm"};
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return kExt.count(ext) > 0;
}

std::vector<fs::path> ListImages(const fs::path& dir) {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && IsImageFile(e.path())) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<std::string> SplitComma(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  return out;
}

// --- video files ---------------------------------------------------------------------

class VideoFileSource final : public CaptureSource {
 public:
  VideoFileSource(const std::string& files, const SourceOptions& options)
      : options_(options), clock_(options.GetClock()), pacer_(clock_) {
    paths_ = SplitComma(files);
    SERDP_CHECK_ARG(!paths_.empty() && paths_.size() <= 2, "video: expected FILE or FILE_LEFT,FILE_RIGHT, got '", files,
                    "'");
    SERDP_CHECK_ARG(paths_.size() == 1 || options.stereo, "video: two files given but stereo not requested");
    for (const auto& p : paths_) {
      auto cap = std::make_unique<cv::VideoCapture>(p, cv::CAP_FFMPEG);
      SERDP_CHECK_THROW(cap->isOpened(), IoError, "video: cannot open '", p, "' (FFmpeg backend)");
      caps_.push_back(std::move(cap));
    }
    split_ = options.stereo && paths_.size() == 1;
    info_.name = "video:" + files + (options.stereo ? (split_ ? " (side-by-side stereo)" : " (stereo)") : "");
    info_.cameras = options.stereo ? 2 : 1;
    info_.fps = caps_[0]->get(cv::CAP_PROP_FPS);
    int w = static_cast<int>(caps_[0]->get(cv::CAP_PROP_FRAME_WIDTH));
    const int h = static_cast<int>(caps_[0]->get(cv::CAP_PROP_FRAME_HEIGHT));
    if (split_) w /= 2;
    info_.size = options.size.width > 0 ? options.size : cv::Size(w, h);
    info_.live = false;
    frame_ns_ = info_.fps > 0 ? static_cast<int64_t>(1e9 / info_.fps) : 33'333'333;
  }

  SourceInfo info() const override { return info_; }

  std::optional<VideoFrame> Read() override {
    while (!pacer_.stopped()) {
      if (!pending_.empty()) {
        VideoFrame f = std::move(pending_.front());
        pending_.pop_front();
        std::lock_guard lock(stats_mutex_);
        ++stats_.delivered;
        return f;
      }
      if (!ReadInstant()) return std::nullopt;
    }
    return std::nullopt;
  }

  void Stop() override { pacer_.Stop(); }
  SourceStats stats() const override {
    std::lock_guard lock(stats_mutex_);
    return stats_;
  }

 private:
  // Reads one frame from each file (or one split frame) into pending_.
  bool ReadInstant() {
    std::vector<cv::Mat> imgs;
    std::vector<int64_t> offsets;
    for (size_t k = 0; k < caps_.size(); ++k) {
      cv::Mat img;
      if (!caps_[k]->read(img) || img.empty()) {
        if (!options_.loop || index_ == 0) return false;
        // Rewind all files together so the pairs stay aligned.
        for (auto& c : caps_) c->set(cv::CAP_PROP_POS_FRAMES, 0);
        loop_offset_ns_ += last_offset_ns_ + frame_ns_;
        return true;
      }
      const double ms = caps_[k]->get(cv::CAP_PROP_POS_MSEC);
      int64_t off = static_cast<int64_t>(ms * 1e6);
      // Some containers report no position: fall back to the nominal rate.
      if (ms <= 0 && index_ > 0) off = index_ * frame_ns_;
      offsets.push_back(off);
      imgs.push_back(std::move(img));
    }
    if (!started_) {
      start_ = clock_.Now();
      started_ = true;
    }
    last_offset_ns_ = offsets[0];
    const Timestamp t = start_ + (offsets[0] + loop_offset_ns_);
    if (options_.realtime && !pacer_.WaitUntil(t)) return false;
    if (split_) {
      const int half = imgs[0].cols / 2;
      cv::Mat l = imgs[0](cv::Rect(0, 0, half, imgs[0].rows)).clone();
      cv::Mat r = imgs[0](cv::Rect(half, 0, half, imgs[0].rows)).clone();
      imgs = {l, r};
      offsets.push_back(offsets[0]);
    }
    for (size_t k = 0; k < imgs.size(); ++k) {
      VideoFrame f;
      f.camera = static_cast<int>(k);
      f.t = start_ + (offsets[k] + loop_offset_ns_);
      f.sequence = index_;
      f.image = MaybeResize(imgs[k], options_.size);
      pending_.push_back(std::move(f));
    }
    ++index_;
    return true;
  }

  SourceOptions options_;
  Clock& clock_;
  Pacer pacer_;
  SourceInfo info_;
  std::vector<std::string> paths_;
  std::vector<std::unique_ptr<cv::VideoCapture>> caps_;
  bool split_ = false;
  int64_t frame_ns_ = 0;
  int64_t index_ = 0;
  bool started_ = false;
  Timestamp start_;
  int64_t loop_offset_ns_ = 0;
  int64_t last_offset_ns_ = 0;
  std::deque<VideoFrame> pending_;
  mutable std::mutex stats_mutex_;
  SourceStats stats_;
};

// --- V4L2 ----------------------------------------------------------------------------

class V4l2Source final : public CaptureSource {
 public:
  V4l2Source(const std::string& devices, const SourceOptions& options) : clock_(options.GetClock()) {
    const auto devs = SplitComma(devices);
    SERDP_CHECK_ARG(!devs.empty() && devs.size() <= 2, "v4l2: expected DEV or DEV_LEFT,DEV_RIGHT, got '", devices, "'");
    SERDP_CHECK_ARG(devs.size() == (options.stereo ? 2u : 1u),
                    "v4l2: ", options.stereo ? "stereo needs two" : "mono needs one", " device(s), got '", devices,
                    "'");
    for (const auto& d : devs) {
      std::unique_ptr<cv::VideoCapture> cap;
      const bool numeric =
          !d.empty() && std::all_of(d.begin(), d.end(), [](unsigned char c) { return std::isdigit(c); });
      if (numeric)
        cap = std::make_unique<cv::VideoCapture>(std::stoi(d), cv::CAP_V4L2);
      else
        cap = std::make_unique<cv::VideoCapture>(d, cv::CAP_V4L2);
      SERDP_CHECK_THROW(cap->isOpened(), IoError, "v4l2: cannot open device '", d, "'");
      if (options.size.width > 0) {
        cap->set(cv::CAP_PROP_FRAME_WIDTH, options.size.width);
        cap->set(cv::CAP_PROP_FRAME_HEIGHT, options.size.height);
      }
      if (options.fps > 0) cap->set(cv::CAP_PROP_FPS, options.fps);
      caps_.push_back(std::move(cap));
    }
    info_.name = "v4l2:" + devices;
    info_.cameras = static_cast<int>(caps_.size());
    info_.size = cv::Size(static_cast<int>(caps_[0]->get(cv::CAP_PROP_FRAME_WIDTH)),
                          static_cast<int>(caps_[0]->get(cv::CAP_PROP_FRAME_HEIGHT)));
    info_.fps = caps_[0]->get(cv::CAP_PROP_FPS);
    info_.live = true;
  }

  SourceInfo info() const override { return info_; }

  std::optional<VideoFrame> Read() override {
    while (!stopped_.load()) {
      if (!pending_.empty()) {
        VideoFrame f = std::move(pending_.front());
        pending_.pop_front();
        std::lock_guard lock(stats_mutex_);
        ++stats_.delivered;
        return f;
      }
      // Grab all first (close in time), then decode.
      std::vector<Timestamp> times;
      bool ok = true;
      for (auto& c : caps_) {
        ok = ok && c->grab();
        times.push_back(clock_.Now());
      }
      if (!ok) {
        std::lock_guard lock(stats_mutex_);
        ++stats_.drops["grab_error"];
        if (++consecutive_errors_ > 50) {
          spdlog::error("{}: 50 consecutive grab failures, stopping", info_.name);
          return std::nullopt;
        }
        continue;
      }
      consecutive_errors_ = 0;
      for (size_t k = 0; k < caps_.size(); ++k) {
        VideoFrame f;
        if (!caps_[k]->retrieve(f.image) || f.image.empty()) {
          std::lock_guard lock(stats_mutex_);
          ++stats_.drops["retrieve_error"];
          continue;
        }
        f.camera = static_cast<int>(k);
        f.t = times[k];
        f.sequence = sequence_[k]++;
        pending_.push_back(std::move(f));
      }
    }
    return std::nullopt;
  }

  // Unblocks at the next grab (V4L2 grabs return within one frame period).
  void Stop() override { stopped_.store(true); }
  SourceStats stats() const override {
    std::lock_guard lock(stats_mutex_);
    return stats_;
  }

 private:
  Clock& clock_;
  SourceInfo info_;
  std::vector<std::unique_ptr<cv::VideoCapture>> caps_;
  std::atomic<bool> stopped_{false};
  int consecutive_errors_ = 0;
  std::array<int64_t, 2> sequence_{0, 0};
  std::deque<VideoFrame> pending_;
  mutable std::mutex stats_mutex_;
  SourceStats stats_;
};

}  // namespace

std::unique_ptr<CaptureSource> OpenImageFolder(const fs::path& dir, const SourceOptions& options) {
  options.Validate();
  SERDP_CHECK_THROW(fs::is_directory(dir), IoError, "folder: '", dir.string(), "' is not a directory");
  const double fps = options.fps > 0 ? options.fps : 30.0;
  const auto frame_ns = static_cast<int64_t>(1e9 / fps);
  std::vector<SequenceEntry> entries;
  if (!options.stereo) {
    const auto files = ListImages(dir);
    for (size_t i = 0; i < files.size(); ++i) entries.push_back({static_cast<int64_t>(i) * frame_ns, 0, files[i]});
    return std::make_unique<SequenceSource>("folder:" + dir.string(), std::move(entries), 1, fps, options,
                                            SourceStats{});
  }
  fs::path l, r;
  for (auto [a, b] : {std::pair{"left", "right"}, std::pair{"cam0", "cam1"}}) {
    if (fs::is_directory(dir / a) && fs::is_directory(dir / b)) {
      l = dir / a;
      r = dir / b;
      break;
    }
  }
  SERDP_CHECK_THROW(!l.empty(), IoError, "folder: stereo needs '", dir.string(),
                    "' to hold left/ and right/ (or cam0/ and cam1/) subfolders");
  const auto lf = ListImages(l), rf = ListImages(r);
  SourceStats stats;
  if (lf.size() != rf.size()) {
    spdlog::warn("folder: {} left vs {} right images; the extra ones are not used", lf.size(), rf.size());
    stats.drops["unmatched_file"] =
        static_cast<int64_t>(std::max(lf.size(), rf.size()) - std::min(lf.size(), rf.size()));
  }
  const size_t n = std::min(lf.size(), rf.size());
  for (size_t i = 0; i < n; ++i) {
    entries.push_back({static_cast<int64_t>(i) * frame_ns, 0, lf[i]});
    entries.push_back({static_cast<int64_t>(i) * frame_ns, 1, rf[i]});
  }
  return std::make_unique<SequenceSource>("folder:" + dir.string() + " (stereo)", std::move(entries), 2, fps, options,
                                          std::move(stats));
}

std::unique_ptr<CaptureSource> OpenEuroc(const fs::path& dir, const SourceOptions& options) {
  options.Validate();
  const fs::path mav = euroc::Mav0Folder(dir);
  SERDP_CHECK_THROW(fs::exists(mav / "cam0" / "data.csv"), IoError, "euroc: '", dir.string(),
                    "' has no mav0/cam0/data.csv");
  const int cameras = options.stereo ? 2 : 1;
  std::vector<SequenceEntry> entries;
  SourceStats stats;
  for (int c = 0; c < cameras; ++c) {
    const fs::path cam = mav / ("cam" + std::to_string(c));
    for (const auto& [ts, name] : euroc::ReadImageCsv(cam / "data.csv")) {
      fs::path file = cam / "data" / name;
      if (!fs::exists(file)) {
        ++stats.drops["missing_file"];
        continue;
      }
      entries.push_back({ts, c, file});
    }
  }
  SERDP_CHECK_THROW(!entries.empty(), IoError, "euroc: no images under ", mav.string());
  // Capture order: by time, left before right at equal times.
  std::stable_sort(entries.begin(), entries.end(), [](const SequenceEntry& a, const SequenceEntry& b) {
    return a.offset_ns != b.offset_ns ? a.offset_ns < b.offset_ns : a.camera < b.camera;
  });
  const int64_t t0 = entries.front().offset_ns;
  for (auto& e : entries) e.offset_ns -= t0;
  // Nominal rate from the median spacing of cam0.
  std::vector<int64_t> dts;
  int64_t prev = -1;
  for (const auto& e : entries) {
    if (e.camera != 0) continue;
    if (prev >= 0) dts.push_back(e.offset_ns - prev);
    prev = e.offset_ns;
  }
  double fps = 0;
  if (!dts.empty()) {
    std::nth_element(dts.begin(), dts.begin() + static_cast<long>(dts.size() / 2), dts.end());
    fps = 1e9 / static_cast<double>(dts[dts.size() / 2]);
  }
  if (stats.drops.count("missing_file"))
    spdlog::info("euroc: {} CSV rows name missing images (skipped)", stats.drops["missing_file"]);
  return std::make_unique<SequenceSource>("euroc:" + dir.string() + (options.stereo ? " (stereo)" : ""),
                                          std::move(entries), cameras, fps, options, std::move(stats));
}

std::unique_ptr<CaptureSource> OpenVideoFile(const std::string& files, const SourceOptions& options) {
  options.Validate();
  return std::make_unique<VideoFileSource>(files, options);
}

std::unique_ptr<CaptureSource> OpenV4l2(const std::string& devices, const SourceOptions& options) {
  options.Validate();
  return std::make_unique<V4l2Source>(devices, options);
}

std::unique_ptr<CaptureSource> OpenSource(const std::string& spec, const SourceOptions& options) {
  const auto colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  const std::string arg = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (kind == "folder") {
    SERDP_CHECK_ARG(!arg.empty(), "camera spec 'folder:DIR' needs a directory");
    return OpenImageFolder(arg, options);
  }
  if (kind == "euroc") {
    SERDP_CHECK_ARG(!arg.empty(), "camera spec 'euroc:DIR' needs a directory");
    return OpenEuroc(arg, options);
  }
  if (kind == "video") {
    SERDP_CHECK_ARG(!arg.empty(), "camera spec 'video:FILE' needs a file");
    return OpenVideoFile(arg, options);
  }
  if (kind == "v4l2") {
    SERDP_CHECK_ARG(!arg.empty(), "camera spec 'v4l2:DEV' needs a device");
    return OpenV4l2(arg, options);
  }
  if (kind == "decklink") {
    DeckLinkOptions dl;
    dl.capture = options;
    if (!arg.empty()) {
      try {
        dl.card = std::stoi(arg);
      } catch (const std::logic_error&) {
        throw InvalidArgument("camera spec 'decklink:N': N must be a card index, got '" + arg + "'");
      }
    }
    return OpenDeckLink(dl);
  }
  throw InvalidArgument("unknown camera spec '" + spec +
                        "' (expected folder:DIR, euroc:DIR, video:FILE, v4l2:DEV or decklink[:N])");
}

// --- SynchronizedCapture --------------------------------------------------------------

SynchronizedCapture::SynchronizedCapture(std::unique_ptr<CaptureSource> source, PairerOptions pairing)
    : source_(std::move(source)), pairer_(pairing) {
  SERDP_CHECK_ARG(source_ != nullptr, "SynchronizedCapture: null source");
  stereo_ = source_->info().cameras == 2;
}

std::optional<CaptureSample> SynchronizedCapture::Next() {
  while (ready_.empty()) {
    auto f = source_->Read();
    if (!f) {
      if (stereo_ && !flushed_) {
        pairer_.Flush();
        flushed_ = true;
        std::lock_guard lock(stats_mutex_);
        stats_snapshot_ = pairer_.stats();
      }
      return std::nullopt;
    }
    if (!stereo_) {
      CaptureSample s;
      f->camera = 0;
      s.frames.push_back(std::move(*f));
      return s;
    }
    for (auto& s : pairer_.Add(std::move(*f))) ready_.push_back(std::move(s));
    std::lock_guard lock(stats_mutex_);
    stats_snapshot_ = pairer_.stats();
  }
  CaptureSample s = std::move(ready_.front());
  ready_.pop_front();
  return s;
}

void SynchronizedCapture::Stop() { source_->Stop(); }

PairerStats SynchronizedCapture::pairing_stats() const {
  std::lock_guard lock(stats_mutex_);
  return stats_snapshot_;
}

}  // namespace serdp::blackmagic
