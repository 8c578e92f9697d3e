#include "videoencoder/writer.h"

#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <deque>
#include <exception>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>
#include <variant>

#include "core/bounded_queue.h"
#include "core/error.h"
#include "core/error_kinds.h"
#include "ffmpeg_util.h"
#include "videoencoder/gpmf.h"

namespace serdp::videoencoder {
using detail::AvErr;

namespace {

constexpr AVRational kVideoTimeBase{1, 90000};
constexpr AVRational kSonarTimeBase{1, 1000000};

const char* ProfileFourcc(ProresProfile p) {
  switch (p) {
    case ProresProfile::kProxy:
      return "apco";
    case ProresProfile::kLt:
      return "apcs";
    case ProresProfile::kStandard:
      return "apcn";
    case ProresProfile::kHq:
      return "apch";
  }
  return "apcn";
}

AVPixelFormat InputPixFmt(int cv_type) {
  switch (cv_type) {
    case CV_8UC1:
      return AV_PIX_FMT_GRAY8;
    case CV_8UC3:
      return AV_PIX_FMT_BGR24;
    case CV_8UC4:
      return AV_PIX_FMT_BGRA;
    case CV_16UC1:
      return AV_PIX_FMT_GRAY16LE;
    case CV_16UC3:
      return AV_PIX_FMT_BGR48LE;
    case CV_16UC4:
      return AV_PIX_FMT_BGRA64LE;
    default:
      return AV_PIX_FMT_NONE;
  }
}

// SMPTE non-drop timecode HH:MM:SS:FF of a wall-clock time (local time, like the original).
std::string Timecode(int64_t wall_ns, double fps) {
  std::time_t secs = static_cast<std::time_t>(wall_ns / 1000000000);
  std::tm tm{};
  localtime_r(&secs, &tm);
  const int rate = std::max(1, static_cast<int>(std::lround(fps)));
  const int frame = static_cast<int>((wall_ns % 1000000000) * rate / 1000000000);
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%02d:%02d:%02d:%02d", tm.tm_hour, tm.tm_min, tm.tm_sec, std::min(frame, rate - 1));
  return buf;
}

}  // namespace

ProresProfile ParseProresProfile(const std::string& name) {
  if (name == "proxy") return ProresProfile::kProxy;
  if (name == "lt") return ProresProfile::kLt;
  if (name == "standard") return ProresProfile::kStandard;
  if (name == "hq") return ProresProfile::kHq;
  throw InvalidArgument("unknown ProRes profile '" + name + "' (expected proxy|lt|standard|hq)");
}
std::string ToString(ProresProfile p) {
  switch (p) {
    case ProresProfile::kProxy:
      return "proxy";
    case ProresProfile::kLt:
      return "lt";
    case ProresProfile::kStandard:
      return "standard";
    case ProresProfile::kHq:
      return "hq";
  }
  return "?";
}
ProresEncoder ParseProresEncoder(const std::string& name) {
  if (name == "prores_aw") return ProresEncoder::kAw;
  if (name == "prores_ks") return ProresEncoder::kKs;
  throw InvalidArgument("unknown ProRes encoder '" + name + "' (expected prores_aw|prores_ks)");
}
std::string ToString(ProresEncoder e) { return e == ProresEncoder::kAw ? "prores_aw" : "prores_ks"; }

std::string ToString(DropReason r) {
  switch (r) {
    case DropReason::kQueueFull:
      return "queue_full";
    case DropReason::kBeforeStart:
      return "before_start";
    case DropReason::kNonMonotonic:
      return "non_monotonic";
    case DropReason::kTooLarge:
      return "too_large";
    case DropReason::kClosed:
      return "closed";
    case DropReason::kEncodeError:
      return "encode_error";
    case DropReason::kCount:
      break;
  }
  return "?";
}

uint64_t TrackStats::total_dropped() const {
  uint64_t n = 0;
  for (auto d : dropped) n += d;
  return n;
}

std::string WriterStats::ToString() const {
  std::ostringstream os;
  auto line = [&](const TrackStats& t) {
    os << t.title << ": added " << t.added << ", written " << t.written << ", bytes " << t.bytes
       << ", queue high water " << t.queue_high_water << ", dropped " << t.total_dropped();
    for (int r = 0; r < static_cast<int>(DropReason::kCount); ++r)
      if (t.dropped[r]) os << " " << videoencoder::ToString(static_cast<DropReason>(r)) << "=" << t.dropped[r];
    os << "\n";
  };
  for (const auto& v : video) line(v);
  line(sonar);
  return os.str();
}

void VideoTrackOptions::Validate() const {
  SERDP_CHECK_ARG(!title.empty(), "video track title must not be empty");
  SERDP_CHECK_ARG(width > 0 && height > 0 && width % 2 == 0, "video track '", title, "': size ", width, "x", height,
                  " invalid (width must be even and > 0, height > 0)");
  SERDP_CHECK_ARG(nominal_fps > 0 && nominal_fps <= 1000, "video track '", title, "': nominal_fps ", nominal_fps,
                  " not in (0, 1000]");
}

void WriterOptions::Validate() const {
  SERDP_CHECK_ARG(!video.empty() || sonar, "writer needs at least one video track or the sonar track");
  SERDP_CHECK_ARG(video.size() <= 8, "at most 8 video tracks, got ", video.size());
  for (const auto& v : video) v.Validate();
  for (size_t i = 0; i < video.size(); ++i)
    for (size_t j = i + 1; j < video.size(); ++j)
      SERDP_CHECK_ARG(video[i].title != video[j].title, "duplicate video track title '", video[i].title, "'");
  SERDP_CHECK_ARG(fragment_duration_s > 0 && fragment_duration_s <= 10, "fragment_duration_s ", fragment_duration_s,
                  " not in (0, 10]");
  SERDP_CHECK_ARG(video_queue > 0 && sonar_queue > 0 && mux_queue > 0, "queue capacities must be > 0");
  SERDP_CHECK_ARG(encoder_threads >= 0 && encoder_threads <= 64, "encoder_threads ", encoder_threads,
                  " not in [0, 64]");
  SERDP_CHECK_ARG(encoder_nice >= 0 && encoder_nice <= 19, "encoder_nice ", encoder_nice, " not in [0, 19]");
}

namespace {

// Raises the calling thread's nice value (Linux: nice is per thread, and threads inherit it
// from the thread that creates them). Best effort: a failure only costs the priority.
void LowerThisThreadPriority(int increment) {
  if (increment <= 0) return;
  const auto tid = static_cast<id_t>(gettid());
  errno = 0;
  const int current = getpriority(PRIO_PROCESS, tid);
  if (errno != 0 || setpriority(PRIO_PROCESS, tid, std::min(19, current + increment)) != 0)
    spdlog::debug("could not lower the encoder thread priority: {}", std::strerror(errno));
}

}  // namespace

struct MovWriter::Impl {
  struct Frame {
    int64_t pts;  // in kVideoTimeBase
    cv::Mat image;
  };
  struct VideoPacket {
    int track;
    detail::PacketPtr pkt;  // pts in kVideoTimeBase
  };
  struct SonarPing {
    int64_t pts_us;
    std::shared_ptr<const std::vector<uint8_t>> bytes;
  };
  using MuxItem = std::variant<VideoPacket, SonarPing>;

  struct VideoTrack {
    VideoTrackOptions opt;
    detail::CodecCtxPtr ctx;
    AVStream* st = nullptr;
    detail::SwsPtr sws;
    AVPixelFormat sws_in = AV_PIX_FMT_NONE;
    std::unique_ptr<BoundedQueue<Frame>> queue;
    std::thread thread;
    std::mutex add_mutex;  // serialises the monotonic check with the push
    int64_t last_pts = INT64_MIN;
    std::deque<int64_t> in_flight;  // pts of frames inside the encoder, in order
  };

  std::filesystem::path path;
  WriterOptions opt;
  const Clock* clock;
  AVFormatContext* fmt = nullptr;
  std::vector<std::unique_ptr<VideoTrack>> tracks;
  AVStream* sonar_st = nullptr;
  std::mutex sonar_mutex;
  int64_t sonar_last_pts = INT64_MIN;
  GpmfSonarEncoder gpmf;
  std::unique_ptr<BoundedQueue<MuxItem>> mux_queue;
  std::thread mux_thread;
  std::atomic<int> encoders_running{0};

  std::mutex t0_mutex;
  std::atomic<bool> have_t0{false};
  Timestamp t0;
  int64_t wall_epoch_ns = 0;
  bool header_written = false;

  mutable std::mutex stats_mutex;
  WriterStats stats;
  std::atomic<bool> closing{false};
  bool closed = false;
  std::mutex close_mutex;
  std::mutex error_mutex;
  std::exception_ptr error;

  void SetError(std::exception_ptr e) {
    std::lock_guard l(error_mutex);
    if (!error) error = e;
  }
  void CountDrop(TrackStats& t, DropReason r) {
    std::lock_guard l(stats_mutex);
    ++t.dropped[static_cast<int>(r)];
  }
  TrackStats& VideoStats(int i) { return stats.video[static_cast<size_t>(i)]; }

  // Time zero from the first sample (or the option), and its wall-clock time.
  Timestamp TimeZero(Timestamp t) {
    if (have_t0.load(std::memory_order_acquire)) return t0;
    std::lock_guard l(t0_mutex);
    if (!have_t0.load()) {
      t0 = opt.start_time ? *opt.start_time : t;
      wall_epoch_ns = opt.wall_epoch_ns ? *opt.wall_epoch_ns : WallClockNowNs() - (clock->Now() - t0);
      have_t0.store(true, std::memory_order_release);
    }
    return t0;
  }

  void Open() {
    detail::InstallFfmpegLogBridge();
    int ret = avformat_alloc_output_context2(&fmt, nullptr, "mov", path.c_str());
    SERDP_CHECK_THROW(ret >= 0 && fmt, CantCreateError, "cannot create MOV muxer for ", path, ": ", AvErr(ret));
    for (size_t i = 0; i < opt.video.size(); ++i) AddVideoStream(opt.video[i]);
    if (opt.sonar) {
      sonar_st = avformat_new_stream(fmt, nullptr);
      sonar_st->codecpar->codec_type = AVMEDIA_TYPE_DATA;
      sonar_st->codecpar->codec_id = AV_CODEC_ID_BIN_DATA;
      sonar_st->codecpar->codec_tag = MKTAG('g', 'p', 'm', 'd');
      sonar_st->time_base = kSonarTimeBase;
      av_dict_set(&sonar_st->metadata, "title", "sonar", 0);
      av_dict_set(&sonar_st->metadata, "handler_name", "GoPro MET", 0);
    }
    ret = avio_open(&fmt->pb, path.c_str(), AVIO_FLAG_WRITE);
    SERDP_CHECK_THROW(ret >= 0, CantCreateError, "cannot create ", path, ": ", AvErr(ret));
    stats.video.resize(tracks.size());
    for (size_t i = 0; i < tracks.size(); ++i) stats.video[i].title = tracks[i]->opt.title;
    stats.sonar.title = "sonar";
  }

  void AddVideoStream(const VideoTrackOptions& vo) {
    auto tr = std::make_unique<VideoTrack>();
    tr->opt = vo;
    const std::string enc_name = ToString(opt.encoder);
    const AVCodec* codec = avcodec_find_encoder_by_name(enc_name.c_str());
    SERDP_CHECK_THROW(codec, Error, "FFmpeg encoder ", enc_name, " not available");
    tr->ctx.reset(avcodec_alloc_context3(codec));
    AVCodecContext* c = tr->ctx.get();
    c->width = vo.width;
    c->height = vo.height;
    c->pix_fmt = AV_PIX_FMT_YUV422P10LE;
    c->time_base = kVideoTimeBase;
    c->framerate = av_d2q(vo.nominal_fps, 1000000);
    c->profile = static_cast<int>(opt.profile);  // FF_PROFILE_PRORES_PROXY..HQ = 0..3
    c->thread_count = opt.encoder_threads;
    const bool hd = vo.height >= 720;
    c->color_primaries = hd ? AVCOL_PRI_BT709 : AVCOL_PRI_SMPTE170M;
    c->color_trc = hd ? AVCOL_TRC_BT709 : AVCOL_TRC_SMPTE170M;
    c->colorspace = hd ? AVCOL_SPC_BT709 : AVCOL_SPC_SMPTE170M;
    c->color_range = AVCOL_RANGE_MPEG;
    c->field_order = AV_FIELD_PROGRESSIVE;
    if (opt.encoder == ProresEncoder::kKs) av_opt_set(c->priv_data, "profile", ToString(opt.profile).c_str(), 0);
    if (fmt->oformat->flags & AVFMT_GLOBALHEADER) c->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
    int ret = avcodec_open2(c, codec, nullptr);
    SERDP_CHECK_THROW(ret >= 0, Error, "cannot open ", enc_name, " for track '", vo.title, "': ", AvErr(ret));
    tr->st = avformat_new_stream(fmt, nullptr);
    avcodec_parameters_from_context(tr->st->codecpar, c);
    const char* tag = ProfileFourcc(opt.profile);
    tr->st->codecpar->codec_tag = MKTAG(tag[0], tag[1], tag[2], tag[3]);
    tr->st->time_base = kVideoTimeBase;
    tr->st->avg_frame_rate = c->framerate;
    tr->st->r_frame_rate = c->framerate;
    av_dict_set(&tr->st->metadata, "title", vo.title.c_str(), 0);
    av_dict_set(&tr->st->metadata, "handler_name", vo.title.c_str(), 0);
    tr->queue = std::make_unique<BoundedQueue<Frame>>(opt.video_queue);
    tracks.push_back(std::move(tr));
  }

  void WriteHeader() {
    // Time zero is known once a sample exists; an empty recording uses "now".
    if (!have_t0.load()) TimeZero(clock->Now());
    for (auto& tr : tracks)
      av_dict_set(&tr->st->metadata, "timecode", Timecode(wall_epoch_ns, tr->opt.nominal_fps).c_str(), 0);
    av_dict_set(&fmt->metadata, "serdp_format", "serdp-mov 1", 0);
    av_dict_set(&fmt->metadata, "serdp_wall_epoch_ns", std::to_string(wall_epoch_ns).c_str(), 0);
    av_dict_set(&fmt->metadata, "serdp_clock_t0_ns", std::to_string(t0.ns).c_str(), 0);
    for (auto& tr : tracks)
      if (!tr->opt.device.empty())
        av_dict_set(&fmt->metadata, ("serdp_device_" + tr->opt.title).c_str(), tr->opt.device.c_str(), 0);
    if (opt.sonar && !opt.sonar_device.empty())
      av_dict_set(&fmt->metadata, "serdp_device_sonar", opt.sonar_device.c_str(), 0);
    if (!opt.calibration.empty()) av_dict_set(&fmt->metadata, "serdp_calibration", opt.calibration.c_str(), 0);
    for (const auto& [k, v] : opt.metadata) av_dict_set(&fmt->metadata, k.c_str(), v.c_str(), 0);

    AVDictionary* mo = nullptr;
    // frag_custom: we cut the fragments ourselves (CutFragmentBefore); see Interleave().
    av_dict_set(&mo, "movflags", "empty_moov+default_base_moof+frag_discont+frag_custom+use_metadata_tags+write_colr",
                0);
    // Samples stay in time order inside a fragment too (not one run per track).
    av_dict_set_int(&mo, "frag_interleave", 1, 0);
    av_dict_set_int(&mo, "use_editlist", 0, 0);  // with frag_discont: tfdt holds each track's true start
    fmt->avoid_negative_ts = AVFMT_AVOID_NEG_TS_MAKE_NON_NEGATIVE;  // never shift our clock
    int ret = avformat_write_header(fmt, &mo);
    av_dict_free(&mo);
    SERDP_CHECK_THROW(ret >= 0, WriteError, "cannot write MOV header to ", path, ": ", AvErr(ret));
    header_written = true;
    ready.resize(fmt->nb_streams);
  }

  void EncoderLoop(int index) {
    LowerThisThreadPriority(opt.encoder_nice);
    VideoTrack& tr = *tracks[static_cast<size_t>(index)];
    try {
      while (auto f = tr.queue->Pop()) Encode(index, &*f);
      Encode(index, nullptr);  // flush
    } catch (...) {
      SetError(std::current_exception());
      tr.queue->Stop();
      while (tr.queue->TryPop()) CountDrop(VideoStats(index), DropReason::kEncodeError);
    }
    encoders_running.fetch_sub(1);
  }

  void Encode(int index, Frame* f) {
    VideoTrack& tr = *tracks[static_cast<size_t>(index)];
    AVCodecContext* c = tr.ctx.get();
    int ret;
    if (f) {
      const AVPixelFormat in = InputPixFmt(f->image.type());
      if (!tr.sws || in != tr.sws_in) {
        tr.sws.reset(sws_getContext(c->width, c->height, in, c->width, c->height, c->pix_fmt, SWS_BICUBIC, nullptr,
                                    nullptr, nullptr));
        SERDP_CHECK_THROW(tr.sws, Error, "cannot create colour converter for track '", tr.opt.title, "'");
        // Same rule as the reader for untagged files: BT.709 for HD, BT.601 for SD.
        const int* coef = sws_getCoefficients(c->height >= 720 ? SWS_CS_ITU709 : SWS_CS_ITU601);
        sws_setColorspaceDetails(tr.sws.get(), coef, 1, coef, 0, 0, 1 << 16, 1 << 16);
        tr.sws_in = in;
      }
      // A fresh picture per frame: the frame-threaded encoder still references the previous
      // one, so reusing it (av_frame_make_writable) copied the whole old picture only to
      // overwrite it, from this thread while an FFmpeg worker could free it -- ordered only by
      // refcount atomics inside libavutil, which TSan cannot see.
      detail::FramePtr frame(av_frame_alloc());
      SERDP_CHECK_THROW(frame, Error, "out of memory for a frame of track '", tr.opt.title, "'");
      frame->format = c->pix_fmt;
      frame->width = c->width;
      frame->height = c->height;
      ret = av_frame_get_buffer(frame.get(), 0);
      SERDP_CHECK_THROW(ret >= 0, Error, "cannot allocate a frame for track '", tr.opt.title, "': ", AvErr(ret));
      const uint8_t* src[4] = {f->image.data, nullptr, nullptr, nullptr};
      const int stride[4] = {static_cast<int>(f->image.step[0]), 0, 0, 0};
      sws_scale(tr.sws.get(), src, stride, 0, c->height, frame->data, frame->linesize);
      frame->pts = f->pts;
      tr.in_flight.push_back(f->pts);
      f->image.release();
      ret = avcodec_send_frame(c, frame.get());
    } else {
      ret = avcodec_send_frame(c, nullptr);
    }
    SERDP_CHECK_THROW(ret >= 0, Error, "encoder for '", tr.opt.title, "' refused a frame: ", AvErr(ret));
    for (;;) {
      auto pkt = detail::MakePacket();
      ret = avcodec_receive_packet(c, pkt.get());
      if (ret == AVERROR(EAGAIN) || ret == AVERROR_EOF) break;
      SERDP_CHECK_THROW(ret >= 0, Error, "encoder for '", tr.opt.title, "' failed: ", AvErr(ret));
      // ProRes is intra-only and never reorders: packets come out in input order, so take the
      // pts from our FIFO (frame-threaded encoders may leave the first packets unstamped).
      SERDP_CHECK_THROW(!tr.in_flight.empty(), Error, "encoder for '", tr.opt.title, "' produced an extra packet");
      pkt->pts = pkt->dts = tr.in_flight.front();
      tr.in_flight.pop_front();
      pkt->flags |= AV_PKT_FLAG_KEY;
      if (!mux_queue->Push(VideoPacket{index, std::move(pkt)})) CountDrop(VideoStats(index), DropReason::kEncodeError);
    }
  }

  void MuxLoop() {
    try {
      while (auto item = mux_queue->Pop()) {
        if (!header_written) WriteHeader();
        if (auto* v = std::get_if<VideoPacket>(&*item)) {
          VideoTrack& tr = *tracks[static_cast<size_t>(v->track)];
          AVPacket* p = v->pkt.get();
          const size_t bytes = static_cast<size_t>(p->size);
          p->stream_index = tr.st->index;
          av_packet_rescale_ts(p, kVideoTimeBase, tr.st->time_base);
          p->duration = av_rescale_q(1, av_inv_q(tr.ctx->framerate), tr.st->time_base);
          Hold(std::move(v->pkt), &VideoStats(v->track), bytes);
        } else {
          auto& s = std::get<SonarPing>(*item);
          const uint64_t wall_us = static_cast<uint64_t>((wall_epoch_ns + s.pts_us * 1000) / 1000);
          std::vector<uint8_t> payload = gpmf.Encode(*s.bytes, wall_us);
          auto pkt = detail::MakePacket();
          int ret = av_new_packet(pkt.get(), static_cast<int>(payload.size()));
          SERDP_CHECK_THROW(ret >= 0, Error, "out of memory for a ", payload.size(), "-byte ping");
          std::memcpy(pkt->data, payload.data(), payload.size());
          pkt->stream_index = sonar_st->index;
          pkt->pts = pkt->dts = av_rescale_q(s.pts_us, kSonarTimeBase, sonar_st->time_base);
          pkt->flags |= AV_PKT_FLAG_KEY;
          pkt->duration = av_rescale_q(100000, kSonarTimeBase, sonar_st->time_base);
          Hold(std::move(pkt), &stats.sonar, s.bytes->size());
        }
      }
      if (!header_written) WriteHeader();
      for (auto& [index, held] : pending) ready[static_cast<size_t>(index)].push_back(std::move(held));
      pending.clear();
      Interleave(true);
      if (!first_stream_seen && stats.sonar.written > 0 && sonar_st && sonar_st->index != 0)
        spdlog::error("{}: no frame on the first video track; the fragmented file's sonar samples may be unreadable",
                      path.string());
      const int ret = av_write_trailer(fmt);  // writes the last fragment
      SERDP_CHECK_THROW(ret >= 0, WriteError, "cannot finish ", path, ": ", AvErr(ret));
    } catch (...) {
      SetError(std::current_exception());
      mux_queue->Stop();
      DropHeld();
    }
  }

  // Holds each stream's newest packet until the next one arrives, so its duration is the real
  // gap (the fragmenter otherwise guesses the duration of a fragment's last sample).
  struct Held {
    detail::PacketPtr pkt;
    TrackStats* stats;
    size_t bytes;
  };
  std::map<int, Held> pending;
  void Hold(detail::PacketPtr pkt, TrackStats* ts, size_t bytes) {
    const int index = pkt->stream_index;
    auto it = pending.find(index);
    if (it != pending.end()) {
      Held& prev = it->second;
      const int64_t gap = pkt->dts - prev.pkt->dts;
      if (gap > 0) {
        prev.pkt->duration = gap;
        pkt->duration = gap;  // best guess for the last sample of the recording
      }
      Held out = std::move(prev);
      it->second = Held{std::move(pkt), ts, bytes};
      ready[static_cast<size_t>(index)].push_back(std::move(out));
      Interleave(false);
    } else {
      pending.emplace(index, Held{std::move(pkt), ts, bytes});
    }
  }

  // Our own interleaver (dts order across streams, at most kMaxInterleaveUs apart) in front of
  // av_write_frame, so we know which samples each fragment holds. Why not FFmpeg's interleaver
  // + frag_duration: with frag_interleave, FFmpeg 5.1's mov muxer writes a fragment's mdat
  // payload *before* its moof when the first stream has no sample in that fragment (sonar after
  // the last video frame, or during a video stall), and readers lose those samples. So a
  // fragment is only cut right before a stream-0 sample, once it already holds one.
  static constexpr int64_t kMaxInterleaveUs = 2'000'000;
  std::vector<std::deque<Held>> ready;  // per stream, dts order
  bool first_stream_seen = false;       // the open fragment holds a stream-0 sample
  int64_t fragment_start_us = 0;

  int64_t DtsUs(const Held& h) const {
    return av_rescale_q(h.pkt->dts, fmt->streams[h.pkt->stream_index]->time_base, AV_TIME_BASE_Q);
  }
  void Interleave(bool drain) {
    for (;;) {
      int best = -1;
      int64_t best_us = 0, newest_us = INT64_MIN;
      bool all_streams = true;
      for (size_t i = 0; i < ready.size(); ++i) {
        if (ready[i].empty()) {
          all_streams = false;
          continue;
        }
        const int64_t head = DtsUs(ready[i].front());
        newest_us = std::max(newest_us, DtsUs(ready[i].back()));
        if (best < 0 || head < best_us) {
          best = static_cast<int>(i);
          best_us = head;
        }
      }
      if (best < 0) return;
      if (!drain && !all_streams && newest_us - best_us < kMaxInterleaveUs) return;
      Held h = std::move(ready[static_cast<size_t>(best)].front());
      ready[static_cast<size_t>(best)].pop_front();
      if (best == 0) CutFragmentBefore(best_us);
      Write(h.pkt.get(), *h.stats, h.bytes);
    }
  }
  // After a muxer error: what waits here is counted as lost, never silently. (noinline: GCC 12
  // warns maybe-uninitialized on the inlined optional<variant> otherwise.)
  [[gnu::noinline]] void DropHeld() {
    for (auto& [index, held] : pending) CountDrop(*held.stats, DropReason::kEncodeError);
    pending.clear();
    for (auto& q : ready)
      for (auto& held : q) CountDrop(*held.stats, DropReason::kEncodeError);
    ready.clear();
    while (auto item = mux_queue->TryPop()) {
      if (auto* v = std::get_if<VideoPacket>(&*item))
        CountDrop(VideoStats(v->track), DropReason::kEncodeError);
      else
        CountDrop(stats.sonar, DropReason::kEncodeError);
    }
  }
  void CutFragmentBefore(int64_t dts_us) {
    const auto max_us = static_cast<int64_t>(opt.fragment_duration_s * 1e6);
    if (first_stream_seen && dts_us - fragment_start_us >= max_us) {
      const int ret = av_write_frame(fmt, nullptr);  // frag_custom: flush the fragment now
      SERDP_CHECK_THROW(ret >= 0, WriteError, "writing a fragment of ", path, " failed: ", AvErr(ret));
      avio_flush(fmt->pb);
      std::lock_guard l(stats_mutex);
      ++stats.fragments;
      first_stream_seen = false;
    }
    if (!first_stream_seen) {
      first_stream_seen = true;
      fragment_start_us = dts_us;
    }
  }

  void Write(AVPacket* p, TrackStats& ts, size_t bytes) {
    int ret = av_write_frame(fmt, p);
    if (ret < 0) {
      CountDrop(ts, DropReason::kEncodeError);
      throw WriteError(::serdp::detail::Concat("writing ", path, " failed: ", AvErr(ret)));
    }
    avio_flush(fmt->pb);  // a finished fragment reaches the OS now, not at the next 32 KiB
    std::lock_guard l(stats_mutex);
    ++ts.written;
    ts.bytes += bytes;
  }
};

MovWriter::MovWriter(std::filesystem::path path, WriterOptions options) : impl_(std::make_unique<Impl>()) {
  options.Validate();
  impl_->path = std::move(path);
  impl_->opt = std::move(options);
  impl_->clock = impl_->opt.clock ? impl_->opt.clock : &SteadyClock::Instance();
  impl_->mux_queue = std::make_unique<BoundedQueue<Impl::MuxItem>>(impl_->opt.mux_queue);
  try {
    // Codecs open on a thread of their own at the encoders' priority, so the FFmpeg worker
    // threads avcodec_open2 creates inherit it and the caller's priority stays as it was.
    std::exception_ptr error;
    std::thread opener([&] {
      LowerThisThreadPriority(impl_->opt.encoder_nice);
      try {
        impl_->Open();
      } catch (...) {
        error = std::current_exception();
      }
    });
    opener.join();
    if (error) std::rethrow_exception(error);
  } catch (...) {
    if (impl_->fmt) {
      if (impl_->fmt->pb) avio_closep(&impl_->fmt->pb);
      avformat_free_context(impl_->fmt);
      impl_->fmt = nullptr;
    }
    throw;
  }
  impl_->encoders_running = static_cast<int>(impl_->tracks.size());
  for (size_t i = 0; i < impl_->tracks.size(); ++i)
    impl_->tracks[i]->thread = std::thread([this, i] { impl_->EncoderLoop(static_cast<int>(i)); });
  impl_->mux_thread = std::thread([this] { impl_->MuxLoop(); });
  spdlog::info("recording to {} ({} video track(s){}, {} {}, fragments <= {} s)", impl_->path.string(),
               impl_->tracks.size(), impl_->opt.sonar ? " + sonar" : "", ToString(impl_->opt.encoder),
               ToString(impl_->opt.profile), impl_->opt.fragment_duration_s);
}

MovWriter::~MovWriter() {
  try {
    Close();
  } catch (const std::exception& e) {
    spdlog::error("closing {}: {}", impl_->path.string(), e.what());
  }
}

const std::filesystem::path& MovWriter::path() const { return impl_->path; }

bool MovWriter::AddVideoFrame(int track, Timestamp t, cv::Mat frame) {
  SERDP_CHECK_ARG(track >= 0 && static_cast<size_t>(track) < impl_->tracks.size(), "video track ", track,
                  " out of range (", impl_->tracks.size(), " tracks)");
  auto& tr = *impl_->tracks[static_cast<size_t>(track)];
  SERDP_CHECK_ARG(frame.cols == tr.opt.width && frame.rows == tr.opt.height, "track '", tr.opt.title, "': frame ",
                  frame.cols, "x", frame.rows, " but the track is ", tr.opt.width, "x", tr.opt.height);
  SERDP_CHECK_ARG(InputPixFmt(frame.type()) != AV_PIX_FMT_NONE, "track '", tr.opt.title,
                  "': frame type must be 8- or 16-bit with 1, 3 or 4 channels");
  TrackStats& ts = impl_->VideoStats(track);
  if (impl_->closing.load()) {
    impl_->CountDrop(ts, DropReason::kClosed);
    return false;
  }
  const Timestamp t0 = impl_->TimeZero(t);
  if (t < t0) {
    impl_->CountDrop(ts, DropReason::kBeforeStart);
    return false;
  }
  const int64_t pts = av_rescale_rnd(t - t0, kVideoTimeBase.den, 1000000000, AV_ROUND_NEAR_INF);
  std::lock_guard l(tr.add_mutex);
  if (pts <= tr.last_pts) {
    impl_->CountDrop(ts, DropReason::kNonMonotonic);
    return false;
  }
  Impl::Frame f{pts, std::move(frame)};
  const bool ok =
      impl_->opt.video_policy == QueuePolicy::kBlock ? tr.queue->Push(std::move(f)) : tr.queue->TryPush(std::move(f));
  if (!ok) {
    impl_->CountDrop(ts, tr.queue->stopped() ? DropReason::kClosed : DropReason::kQueueFull);
    return false;
  }
  tr.last_pts = pts;
  std::lock_guard sl(impl_->stats_mutex);
  ++ts.added;
  return true;
}

bool MovWriter::AddSonar(Timestamp t, std::shared_ptr<const std::vector<uint8_t>> ping) {
  SERDP_CHECK_ARG(impl_->opt.sonar, "AddSonar: the writer has no sonar track");
  SERDP_CHECK_ARG(ping && !ping->empty(), "AddSonar: empty ping");
  TrackStats& ts = impl_->stats.sonar;
  if (impl_->closing.load()) {
    impl_->CountDrop(ts, DropReason::kClosed);
    return false;
  }
  if (ping->size() > kGpmfMaxPingBytes) {
    spdlog::error("sonar ping of {} bytes exceeds the {}-byte GPMF limit; dropped", ping->size(), kGpmfMaxPingBytes);
    impl_->CountDrop(ts, DropReason::kTooLarge);
    return false;
  }
  const Timestamp t0 = impl_->TimeZero(t);
  if (t < t0) {
    impl_->CountDrop(ts, DropReason::kBeforeStart);
    return false;
  }
  const int64_t pts = av_rescale_rnd(t - t0, 1, 1000, AV_ROUND_NEAR_INF);
  std::lock_guard l(impl_->sonar_mutex);
  if (pts <= impl_->sonar_last_pts) {
    impl_->CountDrop(ts, DropReason::kNonMonotonic);
    return false;
  }
  Impl::MuxItem item = Impl::SonarPing{pts, std::move(ping)};
  // Sonar goes straight to the muxer queue, never behind video encoding.
  const bool ok = impl_->opt.sonar_policy == QueuePolicy::kBlock ? impl_->mux_queue->Push(std::move(item))
                                                                 : impl_->mux_queue->TryPush(std::move(item));
  if (!ok) {
    impl_->CountDrop(ts, impl_->mux_queue->stopped() ? DropReason::kClosed : DropReason::kQueueFull);
    return false;
  }
  impl_->sonar_last_pts = pts;
  std::lock_guard sl(impl_->stats_mutex);
  ++ts.added;
  return true;
}

WriterStats MovWriter::Stats() const {
  std::lock_guard l(impl_->stats_mutex);
  WriterStats s = impl_->stats;
  for (size_t i = 0; i < impl_->tracks.size(); ++i) s.video[i].queue_high_water = impl_->tracks[i]->queue->high_water();
  s.sonar.queue_high_water = impl_->mux_queue->high_water();
  return s;
}

WriterStats MovWriter::Close() {
  std::lock_guard cl(impl_->close_mutex);
  if (impl_->closed) return Stats();
  impl_->closing = true;
  for (auto& tr : impl_->tracks) tr->queue->Stop();
  for (auto& tr : impl_->tracks)
    if (tr->thread.joinable()) tr->thread.join();
  impl_->mux_queue->Stop();
  if (impl_->mux_thread.joinable()) impl_->mux_thread.join();
  if (impl_->fmt) {
    if (impl_->fmt->pb) avio_closep(&impl_->fmt->pb);
    avformat_free_context(impl_->fmt);
    impl_->fmt = nullptr;
  }
  impl_->closed = true;
  {
    std::lock_guard l(impl_->error_mutex);
    if (impl_->error) std::rethrow_exception(impl_->error);
  }
  if (impl_->opt.finalize_indexed) {
    const auto start = std::chrono::steady_clock::now();
    const std::string tmp = impl_->path.string() + ".indexing";
    std::vector<AVRational> rates;
    for (const auto& tr : impl_->tracks) rates.push_back(av_d2q(tr->opt.nominal_fps, 1000000));
    try {
      detail::RemuxToIndexed(impl_->path.string(), tmp, rates);
      std::filesystem::rename(tmp, impl_->path);
    } catch (...) {
      // The fragmented original stays as it is (readable); a partial copy is not left behind.
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw;
    }
    impl_->stats.finalize_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  WriterStats s = Stats();
  spdlog::info("closed {}:\n{}", impl_->path.string(), s.ToString());
  return s;
}

}  // namespace serdp::videoencoder
