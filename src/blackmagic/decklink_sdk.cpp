// DeckLink backend. Compiled only with the DeckLink SDK (see decklink.h). UNTESTED: written
// from the SDK documentation (Desktop Video SDK 11/12 API), no card was available.
#include <DeckLinkAPI.h>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include <atomic>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>

#include "blackmagic/decklink.h"
#include "blackmagic/v210.h"
#include "bmsdi/vanc.h"
#include "core/error.h"

namespace serdp::blackmagic {

namespace {

BMDDisplayMode ModeFromName(const std::string& m) {
  if (m == "1080p25") return bmdModeHD1080p25;
  if (m == "1080p2997") return bmdModeHD1080p2997;
  if (m == "1080p30") return bmdModeHD1080p30;
  if (m == "1080p50") return bmdModeHD1080p50;
  if (m == "1080p5994") return bmdModeHD1080p5994;
  if (m == "1080p60") return bmdModeHD1080p6000;
  if (m == "2160p25") return bmdMode4K2160p25;
  if (m == "2160p2997") return bmdMode4K2160p2997;
  if (m == "2160p30") return bmdMode4K2160p30;
  return bmdModeHD1080p2997;  // "detect": start here, format detection switches
}

IDeckLink* CardAt(int index) {
  IDeckLinkIterator* it = CreateDeckLinkIteratorInstance();
  SERDP_CHECK_THROW(it != nullptr, Error, "decklink: the DeckLink driver (libDeckLinkAPI.so) is not installed");
  IDeckLink* card = nullptr;
  for (int i = 0; it->Next(&card) == S_OK; ++i) {
    if (i == index) break;
    card->Release();
    card = nullptr;
  }
  it->Release();
  SERDP_CHECK_THROW(card != nullptr, Error, "decklink: no card with index ", index);
  return card;
}

cv::Mat FrameToMat(IDeckLinkVideoFrame* f, bool keep_10bit) {
  void* bytes = nullptr;
  f->GetBytes(&bytes);
  const int w = static_cast<int>(f->GetWidth()), h = static_cast<int>(f->GetHeight());
  const auto rb = static_cast<size_t>(f->GetRowBytes());
  if (f->GetPixelFormat() == bmdFormat10BitYUV) {
    cv::Mat bgr16 = YCbCr422ToBgr16(UnpackV210(bytes, w, h, rb));
    if (keep_10bit) return bgr16;
    cv::Mat out;
    bgr16.convertTo(out, CV_8U, 1.0 / 257.0);
    return out;
  }
  // 8-bit UYVY fallback.
  cv::Mat uyvy(h, w, CV_8UC2, bytes, rb), out;
  cv::cvtColor(uyvy, out, cv::COLOR_YUV2BGR_UYVY);
  return out;
}

class DeckLinkSource final : public CaptureSource, public IDeckLinkInputCallback, public CameraControlOutput {
 public:
  explicit DeckLinkSource(const DeckLinkOptions& o) : opt_(o), clock_(o.capture.GetClock()) {
    card_ = CardAt(o.card);
    SERDP_CHECK_THROW(card_->QueryInterface(IID_IDeckLinkInput, reinterpret_cast<void**>(&input_)) == S_OK, Error,
                      "decklink: card ", o.card, " has no input");
    IDeckLinkProfileAttributes* attr = nullptr;
    bool detect = false;
    if (card_->QueryInterface(IID_IDeckLinkProfileAttributes, reinterpret_cast<void**>(&attr)) == S_OK) {
      attr->GetFlag(BMDDeckLinkSupportsInputFormatDetection, &detect);
      attr->Release();
    }
    BMDVideoInputFlags flags = bmdVideoInputFlagDefault;
    if (o.mode == "detect") {
      SERDP_CHECK_THROW(detect, Error, "decklink: card ", o.card, " cannot detect the input format; give a mode");
      flags |= bmdVideoInputEnableFormatDetection;
    }
    if (o.capture.stereo) {
      IDeckLinkConfiguration* cfg = nullptr;
      if (card_->QueryInterface(IID_IDeckLinkConfiguration, reinterpret_cast<void**>(&cfg)) == S_OK) {
        cfg->SetFlag(bmdDeckLinkConfigSDIInput3DPayloadOverride, true);
        cfg->Release();
      }
      flags |= bmdVideoInputDualStream3D;
    }
    mode_ = ModeFromName(o.mode);
    flags_ = flags;
    input_->SetCallback(this);
    SERDP_CHECK_THROW(input_->EnableVideoInput(mode_, bmdFormat10BitYUV, flags_) == S_OK, Error,
                      "decklink: cannot enable 10-bit input in mode ", o.mode, o.capture.stereo ? " (3D)" : "");
    if (o.camera_control) EnableOutput();
    SERDP_CHECK_THROW(input_->StartStreams() == S_OK, Error, "decklink: cannot start streams");
    info_.name = "decklink:" + std::to_string(o.card) + (o.capture.stereo ? " (dual-stream 3D)" : "");
    info_.cameras = o.capture.stereo ? 2 : 1;
    info_.live = true;
    info_.bit_depth = o.keep_10bit ? 10 : 8;
  }

  ~DeckLinkSource() override {
    Stop();
    if (output_thread_.joinable()) output_thread_.join();
    if (input_) {
      input_->StopStreams();
      input_->DisableVideoInput();
      input_->SetCallback(nullptr);
      input_->Release();
    }
    if (output_) {
      output_->DisableVideoOutput();
      output_->Release();
    }
    if (card_) card_->Release();
  }

  // CaptureSource
  SourceInfo info() const override {
    std::lock_guard l(mutex_);
    return info_;
  }
  std::optional<VideoFrame> Read() override {
    std::unique_lock l(mutex_);
    cv_.wait(l, [&] { return stopped_ || !frames_.empty(); });
    if (frames_.empty()) return std::nullopt;
    VideoFrame f = std::move(frames_.front());
    frames_.pop_front();
    ++stats_.delivered;
    return f;
  }
  void Stop() override {
    std::lock_guard l(mutex_);
    stopped_ = true;
    cv_.notify_all();
  }
  SourceStats stats() const override {
    std::lock_guard l(mutex_);
    return stats_;
  }
  CameraControlOutput* camera_control() override { return output_ ? this : nullptr; }

  // CameraControlOutput: one group per output frame, sent once.
  void Send(const std::vector<uint8_t>& group) override {
    CheckCommandGroup(group);
    std::lock_guard l(mutex_);
    if (pending_control_.size() < 64) pending_control_.push_back(group);
  }
  std::string name() const override { return "decklink-vanc"; }

  // IDeckLinkInputCallback (driver thread): stamp, convert, queue; never block.
  HRESULT STDMETHODCALLTYPE VideoInputFrameArrived(IDeckLinkVideoInputFrame* frame,
                                                   IDeckLinkAudioInputPacket*) override {
    if (!frame) return S_OK;
    const Timestamp t = clock_.Now();
    if (frame->GetFlags() & bmdFrameHasNoInputSource) {
      Count("no_input_signal");
      return S_OK;
    }
    std::vector<VideoFrame> out;
    VideoFrame l;
    l.t = t;
    l.camera = 0;
    l.image = FrameToMat(frame, opt_.keep_10bit);
    out.push_back(std::move(l));
    if (opt_.capture.stereo) {
      IDeckLinkVideoFrame3DExtensions* ext = nullptr;
      IDeckLinkVideoFrame* right = nullptr;
      if (frame->QueryInterface(IID_IDeckLinkVideoFrame3DExtensions, reinterpret_cast<void**>(&ext)) == S_OK &&
          ext->GetFrameForRightEye(&right) == S_OK) {
        VideoFrame r;
        r.t = t;  // delivered together with the left eye
        r.camera = 1;
        r.image = FrameToMat(right, opt_.keep_10bit);
        out.push_back(std::move(r));
        right->Release();
      } else {
        Count("missing_right_eye");
      }
      if (ext) ext->Release();
    }
    std::lock_guard lk(mutex_);
    if (frames_.size() + out.size() > opt_.queue_frames) {
      stats_.drops["queue_full"] += static_cast<int64_t>(out.size());
      return S_OK;
    }
    for (auto& f : out) {
      f.sequence = sequence_;
      info_.size = f.image.size();
      frames_.push_back(std::move(f));
    }
    ++sequence_;
    cv_.notify_all();
    return S_OK;
  }

  HRESULT STDMETHODCALLTYPE VideoInputFormatChanged(BMDVideoInputFormatChangedEvents, IDeckLinkDisplayMode* mode,
                                                    BMDDetectedVideoInputFormatFlags) override {
    if (!mode) return S_OK;
    spdlog::info("decklink: input format changed to {}x{}", mode->GetWidth(), mode->GetHeight());
    input_->PauseStreams();
    mode_ = mode->GetDisplayMode();
    input_->EnableVideoInput(mode_, bmdFormat10BitYUV, flags_);
    input_->FlushStreams();
    input_->StartStreams();
    return S_OK;
  }

  // IUnknown: the object is owned by the unique_ptr, not by the driver's reference count.
  HRESULT STDMETHODCALLTYPE QueryInterface(REFIID, LPVOID* ppv) override {
    *ppv = nullptr;
    return E_NOINTERFACE;
  }
  ULONG STDMETHODCALLTYPE AddRef() override { return ++refs_; }
  ULONG STDMETHODCALLTYPE Release() override { return --refs_; }

 private:
  void Count(const char* reason) {
    std::lock_guard l(mutex_);
    ++stats_.drops[reason];
  }

  // Output on the same card for VANC: one frame per period, carrying at most one command
  // group in line 16 (sent once), else blank. DisplayVideoFrameSync keeps it simple.
  void EnableOutput() {
    if (card_->QueryInterface(IID_IDeckLinkOutput, reinterpret_cast<void**>(&output_)) != S_OK) {
      spdlog::warn("decklink: card has no output; camera control disabled");
      output_ = nullptr;
      return;
    }
    if (output_->EnableVideoOutput(mode_, bmdVideoOutputVANC) != S_OK) {
      spdlog::warn("decklink: cannot enable VANC output; camera control disabled");
      output_->Release();
      output_ = nullptr;
      return;
    }
    output_thread_ = std::thread([this] { OutputLoop(); });  // joined in the destructor
  }

  void OutputLoop() {
    const int w = 1920, h = 1080;
    const auto rb = static_cast<int32_t>(V210RowBytes(w));
    while (true) {
      std::vector<uint8_t> group;
      {
        std::unique_lock l(mutex_);
        cv_.wait_for(l, std::chrono::milliseconds(33), [&] { return stopped_ || !pending_control_.empty(); });
        if (stopped_) return;
        if (pending_control_.empty()) continue;
        group = std::move(pending_control_.front());
        pending_control_.pop_front();
      }
      IDeckLinkMutableVideoFrame* f = nullptr;
      if (output_->CreateVideoFrame(w, h, rb, bmdFormat10BitYUV, bmdFrameFlagDefault, &f) != S_OK) continue;
      IDeckLinkVideoFrameAncillary* anc = nullptr;
      if (output_->CreateAncillaryData(bmdFormat10BitYUV, &anc) == S_OK) {
        void* line = nullptr;
        if (anc->GetBufferForVerticalBlankingLine(bmsdi::kVancLine, &line) == S_OK) {
          bmsdi::VancOptions vo;
          vo.line_width = w;
          const auto words = bmsdi::EncodeVancLine(group, vo);
          std::memcpy(line, words.data(), words.size() * sizeof(uint32_t));
        }
        f->SetAncillaryData(anc);
        anc->Release();
      }
      output_->DisplayVideoFrameSync(f);
      f->Release();
    }
  }

  DeckLinkOptions opt_;
  Clock& clock_;
  IDeckLink* card_ = nullptr;
  IDeckLinkInput* input_ = nullptr;
  IDeckLinkOutput* output_ = nullptr;
  std::thread output_thread_;
  BMDDisplayMode mode_ = bmdModeHD1080p2997;
  BMDVideoInputFlags flags_ = bmdVideoInputFlagDefault;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<VideoFrame> frames_;
  std::deque<std::vector<uint8_t>> pending_control_;
  bool stopped_ = false;
  int64_t sequence_ = 0;
  SourceInfo info_;
  SourceStats stats_;
  std::atomic<ULONG> refs_{1};
};

}  // namespace

bool DeckLinkCompiled() { return true; }

std::vector<std::string> ListDeckLinkCards() {
  std::vector<std::string> out;
  IDeckLinkIterator* it = CreateDeckLinkIteratorInstance();
  if (!it) return out;
  IDeckLink* card = nullptr;
  for (int i = 0; it->Next(&card) == S_OK; ++i) {
    const char* name = nullptr;
    std::string n = "?";
    if (card->GetDisplayName(&name) == S_OK && name) {
      n = name;
      free(const_cast<char*>(name));
    }
    out.push_back(std::to_string(i) + ": " + n);
    card->Release();
  }
  it->Release();
  return out;
}

std::unique_ptr<CaptureSource> OpenDeckLink(const DeckLinkOptions& options) {
  options.Validate();
  return std::make_unique<DeckLinkSource>(options);
}

}  // namespace serdp::blackmagic
