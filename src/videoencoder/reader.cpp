#include "videoencoder/reader.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <mutex>
#include <set>
#include <sstream>

#include "core/error.h"
#include "ffmpeg_util.h"
#include "mov_boxes.h"
#include "videoencoder/gpmf.h"

namespace serdp::videoencoder {
using detail::AvErr;

std::string ToString(TrackKind k) {
  switch (k) {
    case TrackKind::kVideo:
      return "video";
    case TrackKind::kSonar:
      return "sonar";
    case TrackKind::kTimecode:
      return "timecode";
    case TrackKind::kOther:
      return "other";
  }
  return "other";
}

std::string RecoveryInfo::ToString() const {
  std::ostringstream os;
  if (!truncated) {
    os << "complete (" << file_bytes << " bytes" << (fragmented ? ", fragmented" : "") << ")";
  } else {
    os << "truncated: recovered " << usable_bytes << " of " << file_bytes << " bytes (" << fragments
       << " complete fragments; " << (file_bytes - usable_bytes) << " bytes of the unfinished fragment lost)";
  }
  return os.str();
}

void ReaderOptions::Validate() const {
  SERDP_CHECK_ARG(depth == 8 || depth == 16, "reader depth must be 8 or 16, got ", depth);
  SERDP_CHECK_ARG(decoder_threads >= 0 && decoder_threads <= 64, "decoder_threads ", decoder_threads,
                  " not in [0, 64]");
}

namespace {

constexpr AVRational kNs{1, 1000000000};

std::string FourccString(uint32_t tag) {
  std::string s;
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((tag >> (8 * i)) & 0xff);
    s += (c >= 32 && c < 127) ? c : '.';
  }
  return tag ? s : "";
}

std::string Tag(AVDictionary* d, const char* key) {
  AVDictionaryEntry* e = av_dict_get(d, key, nullptr, 0);
  return e && e->value ? e->value : "";
}

}  // namespace

// The bits of an enum field as int, without loading it as the enum type.
template <typename E>
int EnumValue(const E& e) {
  static_assert(sizeof(E) == sizeof(int));
  int v = 0;
  std::memcpy(&v, &e, sizeof v);
  return v;
}

struct EncodedVideo {
  detail::PacketPtr pkt;
  int video = -1;  // the lane's video track
  int64_t index = 0;
};

struct MovReader::Impl {
  struct Lane {
    int track = -1;  // index into tracks
    int video = -1;  // index into video_tracks, -1 for sonar
    AVFormatContext* fmt = nullptr;
    AVIOContext* io = nullptr;
    int stream = -1;
    AVRational tb{1, 1};
    detail::PacketPtr head;
    int64_t head_pts_ns = 0;
    bool eof = false;
    int64_t next_index = 0;
    detail::CodecCtxPtr dec;
    detail::SwsPtr sws;
    AVPixelFormat sws_fmt = AV_PIX_FMT_NONE;
    detail::FramePtr frame;
    bool deferred = false;    // intra-only codec with defer_decode: packets handed out
    std::mutex decode_mutex;  // the decoder of a deferred lane runs on the caller's thread
    // A lane whose decoder fails to open is dropped before it joins `lanes`: it must close its
    // demuxer itself (found by fuzz_mov: LeakSanitizer on a file with an unknown video codec).
    Lane() = default;
    Lane(const Lane&) = delete;
    Lane& operator=(const Lane&) = delete;
    ~Lane() { Close(fmt, io); }
  };

  std::string path;
  ReaderOptions opt;
  RecoveryInfo recovery;
  std::vector<TrackInfo> tracks;
  std::vector<int> video_tracks;
  int sonar_track = -1;
  std::map<std::string, std::string> metadata;
  std::vector<std::unique_ptr<Lane>> lanes;  // video lanes first (in order), then sonar
  int64_t corrupt = 0;
  std::atomic<int64_t> corrupt_frames{0};

  AVFormatContext* OpenCtx(AVIOContext** io) {
    AVFormatContext* fmt = avformat_alloc_context();
    if (recovery.truncated) {
      *io = detail::OpenClippedIo(path, recovery.usable_bytes);
      fmt->pb = *io;
      fmt->flags |= AVFMT_FLAG_CUSTOM_IO;
    }
    const AVInputFormat* mov = av_find_input_format("mov");
    // Edit lists only shift time: files that never set the last sample's duration (the
    // original recorder) would otherwise lose that sample to the edit's end.
    AVDictionary* o = nullptr;
    av_dict_set(&o, "advanced_editlist", "0", 0);
    int ret = avformat_open_input(&fmt, path.c_str(), mov, &o);
    av_dict_free(&o);
    if (ret < 0) {
      detail::FreeClippedIo(io);
      throw FormatError(::serdp::detail::Concat(path, ": cannot open as QuickTime: ", AvErr(ret)));
    }
    return fmt;
  }
  static void Close(AVFormatContext*& fmt, AVIOContext*& io) {
    if (fmt) avformat_close_input(&fmt);
    detail::FreeClippedIo(&io);
  }

  void Open() {
    detail::InstallFfmpegLogBridge();
    recovery = detail::ScanMovFile(path);
    AVIOContext* io = nullptr;
    AVFormatContext* fmt = OpenCtx(&io);
    for (AVDictionaryEntry* e = nullptr; (e = av_dict_get(fmt->metadata, "", e, AV_DICT_IGNORE_SUFFIX));)
      metadata[e->key] = e->value;
    // Classify streams and name the video tracks.
    std::vector<std::string> roles;
    for (unsigned i = 0; i < fmt->nb_streams; ++i) {
      AVStream* st = fmt->streams[i];
      const AVCodecParameters* p = st->codecpar;
      TrackInfo t;
      t.stream_index = static_cast<int>(i);
      t.codec = avcodec_get_name(p->codec_id);
      t.codec_tag = FourccString(p->codec_tag);
      if (p->codec_type == AVMEDIA_TYPE_VIDEO && !(st->disposition & AV_DISPOSITION_ATTACHED_PIC)) {
        t.kind = TrackKind::kVideo;
        t.width = p->width;
        t.height = p->height;
        std::string r = Tag(st->metadata, "title");
        if (r.empty()) r = Tag(st->metadata, "handler_name");
        t.role = r;
        video_tracks.push_back(static_cast<int>(tracks.size()));
      } else if (p->codec_tag == MKTAG('g', 'p', 'm', 'd') ||
                 (p->codec_type == AVMEDIA_TYPE_DATA && p->codec_id == AV_CODEC_ID_BIN_DATA)) {
        t.kind = sonar_track < 0 ? TrackKind::kSonar : TrackKind::kOther;
        t.role = "sonar";
        if (sonar_track < 0) sonar_track = static_cast<int>(tracks.size());
      } else if (p->codec_tag == MKTAG('t', 'm', 'c', 'd')) {
        t.kind = TrackKind::kTimecode;
        t.role = "timecode";
      }
      tracks.push_back(t);
    }
    AssignRoles();
    CountSamples(fmt);
    Close(fmt, io);
    if (opt.video)
      for (size_t v = 0; v < video_tracks.size(); ++v) AddLane(video_tracks[v], static_cast<int>(v));
    if (sonar_track >= 0 && opt.sonar) AddLane(sonar_track, -1);
  }

  // Our files say left/right/cam0 in the handler name; others get names by order.
  void AssignRoles() {
    const std::set<std::string> known = {"left", "right", "cam0", "cam1"};
    bool all_known = true;
    std::set<std::string> seen;
    for (int v : video_tracks) {
      const std::string& r = tracks[static_cast<size_t>(v)].role;
      if (!known.count(r) || seen.count(r)) all_known = false;
      seen.insert(r);
    }
    if (all_known) return;
    for (size_t i = 0; i < video_tracks.size(); ++i) {
      std::string r = video_tracks.size() == 1   ? "cam0"
                      : video_tracks.size() == 2 ? (i == 0 ? "left" : "right")
                                                 : "cam" + std::to_string(i);
      tracks[static_cast<size_t>(video_tracks[i])].role = r;
    }
  }

  // Walks the whole index without reading payloads (every stream discarded), so fragmented
  // files have all their moofs parsed, then reads counts and time spans from the index.
  void CountSamples(AVFormatContext* fmt) {
    for (unsigned i = 0; i < fmt->nb_streams; ++i) fmt->streams[i]->discard = AVDISCARD_ALL;
    auto pkt = detail::MakePacket();
    while (av_read_frame(fmt, pkt.get()) >= 0) av_packet_unref(pkt.get());
    for (auto& t : tracks) {
      AVStream* st = fmt->streams[t.stream_index];
      const int n = avformat_index_get_entries_count(st);
      t.sample_count = n;
      if (n <= 0) continue;
      int64_t lo = INT64_MAX, hi = INT64_MIN;
      for (int i = 0; i < n; ++i) {
        const AVIndexEntry* e = avformat_index_get_entry(st, i);
        lo = std::min(lo, e->timestamp);
        hi = std::max(hi, e->timestamp);
      }
      t.first_pts_s = static_cast<double>(lo) * av_q2d(st->time_base);
      t.last_pts_s = static_cast<double>(hi) * av_q2d(st->time_base);
      if (n > 1 && hi > lo) t.frame_rate = (n - 1) / (t.last_pts_s - t.first_pts_s);
    }
  }

  void AddLane(int track, int video) {
    auto lane = std::make_unique<Lane>();
    lane->track = track;
    lane->video = video;
    lane->fmt = OpenCtx(&lane->io);
    lane->stream = tracks[static_cast<size_t>(track)].stream_index;
    for (unsigned i = 0; i < lane->fmt->nb_streams; ++i)
      lane->fmt->streams[i]->discard = static_cast<int>(i) == lane->stream ? AVDISCARD_DEFAULT : AVDISCARD_ALL;
    AVStream* st = lane->fmt->streams[lane->stream];
    lane->tb = st->time_base;
    if (video >= 0 && opt.decode_video) {
      const AVCodec* codec = avcodec_find_decoder(st->codecpar->codec_id);
      SERDP_CHECK_THROW(codec, FormatError, path, ": no decoder for video codec ",
                        avcodec_get_name(st->codecpar->codec_id));
      lane->dec.reset(avcodec_alloc_context3(codec));
      avcodec_parameters_to_context(lane->dec.get(), st->codecpar);
      lane->dec->thread_count = opt.decoder_threads;
      lane->dec->thread_type = FF_THREAD_SLICE;  // one frame out per packet in
      int ret = avcodec_open2(lane->dec.get(), codec, nullptr);
      SERDP_CHECK_THROW(ret >= 0, FormatError, path, ": cannot open decoder: ", AvErr(ret));
      lane->frame.reset(av_frame_alloc());
      const AVCodecDescriptor* desc = avcodec_descriptor_get(st->codecpar->codec_id);
      lane->deferred = opt.defer_decode && desc && (desc->props & AV_CODEC_PROP_INTRA_ONLY);
    }
    lanes.push_back(std::move(lane));
  }

  void Fill(Lane& l) {
    while (!l.head && !l.eof) {
      auto pkt = detail::MakePacket();
      const int ret = av_read_frame(l.fmt, pkt.get());
      if (ret == AVERROR_EOF) {
        l.eof = true;
        break;
      }
      if (ret < 0) {
        spdlog::warn("{}: read error on stream {}: {}; treating as end", path, l.stream, AvErr(ret));
        l.eof = true;
        break;
      }
      if (pkt->stream_index != l.stream) continue;
      const int64_t ts = pkt->pts != AV_NOPTS_VALUE ? pkt->pts : pkt->dts;
      l.head_pts_ns = av_rescale_q(ts, l.tb, kNs);
      l.head = std::move(pkt);
    }
  }

  // Decodes one packet (the lane's decode_mutex held); empty Mat, warned and counted, if it fails.
  cv::Mat DecodeOrSkip(Lane& l, const AVPacket* pkt, int64_t index) {
    try {
      return Decode(l, pkt, index);
    } catch (const FormatError& e) {
      ++corrupt_frames;
      spdlog::warn("{}: video frame skipped: {}", path, e.what());
      avcodec_flush_buffers(l.dec.get());
      return {};
    }
  }

  cv::Mat Decode(Lane& l, const AVPacket* pkt, int64_t index) {
    int ret = avcodec_send_packet(l.dec.get(), pkt);
    SERDP_CHECK_THROW(ret >= 0, FormatError, path, ": decoding frame ", index, " of track ",
                      tracks[static_cast<size_t>(l.track)].role, " failed: ", AvErr(ret));
    ret = avcodec_receive_frame(l.dec.get(), l.frame.get());
    SERDP_CHECK_THROW(ret >= 0, FormatError, path, ": no picture for frame ", index, " of track ",
                      tracks[static_cast<size_t>(l.track)].role, ": ", AvErr(ret));
    AVFrame* f = l.frame.get();
    const AVPixelFormat src = static_cast<AVPixelFormat>(f->format);
    const AVPixelFormat dst = opt.depth == 16 ? AV_PIX_FMT_BGR48LE : AV_PIX_FMT_BGR24;
    if (!l.sws || src != l.sws_fmt) {
      l.sws.reset(
          sws_getContext(f->width, f->height, src, f->width, f->height, dst, SWS_BICUBIC, nullptr, nullptr, nullptr));
      SERDP_CHECK_THROW(l.sws, Error, "cannot convert pixel format ", av_get_pix_fmt_name(src));
      // Tagged matrix (frame, then container); untagged: BT.709 for HD, BT.601 for SD, as FFmpeg.
      // Read as int: FFmpeg copies the file's tag unchecked, and loading a value outside the enum
      // as the enum is undefined behaviour (fuzz_mov). Unknown values count as unspecified.
      int cs =
          EnumValue(f->colorspace) != AVCOL_SPC_UNSPECIFIED ? EnumValue(f->colorspace) : EnumValue(l.dec->colorspace);
      if (cs < 0 || cs >= AVCOL_SPC_NB || cs == AVCOL_SPC_UNSPECIFIED || cs == AVCOL_SPC_RESERVED)
        cs = f->height >= 720 ? AVCOL_SPC_BT709 : AVCOL_SPC_BT470BG;
      const int* coef = sws_getCoefficients(cs == AVCOL_SPC_BT709 ? SWS_CS_ITU709 : SWS_CS_ITU601);
      const int src_full = EnumValue(l.dec->color_range) == AVCOL_RANGE_JPEG ? 1 : 0;
      sws_setColorspaceDetails(l.sws.get(), coef, src_full, coef, 1, 0, 1 << 16, 1 << 16);
      l.sws_fmt = src;
    }
    cv::Mat out(f->height, f->width, opt.depth == 16 ? CV_16UC3 : CV_8UC3);
    uint8_t* dst_data[4] = {out.data, nullptr, nullptr, nullptr};
    const int dst_stride[4] = {static_cast<int>(out.step[0]), 0, 0, 0};
    sws_scale(l.sws.get(), f->data, f->linesize, 0, f->height, dst_data, dst_stride);
    av_frame_unref(f);
    return out;
  }

  std::optional<Sample> Next() {
    for (;;) {
      Lane* best = nullptr;
      for (auto& l : lanes) {
        Fill(*l);
        if (l->head && (!best || l->head_pts_ns < best->head_pts_ns)) best = l.get();
      }
      if (!best) return std::nullopt;
      detail::PacketPtr pkt = std::move(best->head);
      const Timestamp pts(best->head_pts_ns);
      const int64_t index = best->next_index++;
      if (best->video >= 0) {
        VideoSample v;
        v.track = best->video;
        v.index = index;
        v.pts = pts;
        if (best->deferred) {
          v.packet = std::make_shared<const EncodedVideo>(EncodedVideo{std::move(pkt), best->video, index});
        } else if (best->dec) {
          std::lock_guard lock(best->decode_mutex);
          v.image = DecodeOrSkip(*best, pkt.get(), index);
        }
        return v;
      }
      try {
        GpmfPingPayload g = DecodeGpmfPing(std::span<const uint8_t>(pkt->data, static_cast<size_t>(pkt->size)));
        SonarSample s;
        s.index = index;
        s.pts = pts;
        s.wall_us = g.timestamp_us;
        s.bytes = std::make_shared<const std::vector<uint8_t>>(std::move(g.ping));
        return s;
      } catch (const FormatError& e) {
        ++corrupt;
        spdlog::warn("{}: sonar sample {} at {:.6f} s skipped: {}", path, index, pts.seconds(), e.what());
      }
    }
  }

  void Seek(Timestamp t) {
    for (auto& l : lanes) {
      const int64_t ts = av_rescale_q(t.ns, kNs, l->tb);
      int ret = av_seek_frame(l->fmt, l->stream, ts, AVSEEK_FLAG_BACKWARD);
      if (ret < 0) ret = av_seek_frame(l->fmt, l->stream, ts, AVSEEK_FLAG_ANY);
      SERDP_CHECK_THROW(ret >= 0, Error, path, ": seek to ", t.seconds(), " s failed: ", AvErr(ret));
      if (l->dec) {
        std::lock_guard lock(l->decode_mutex);
        avcodec_flush_buffers(l->dec.get());
      }
      l->head.reset();
      l->eof = false;
      // Re-derive the sample number from the index so extraction names stay stable.
      AVStream* st = l->fmt->streams[l->stream];
      int idx = av_index_search_timestamp(st, ts, 0);  // first entry >= ts
      l->next_index = idx >= 0 ? idx : avformat_index_get_entries_count(st);
      while (true) {
        Fill(*l);
        if (!l->head || l->head_pts_ns >= t.ns) break;
        l->head.reset();
      }
      if (l->head) {
        int i = av_index_search_timestamp(st, av_rescale_q(l->head_pts_ns, kNs, l->tb), AVSEEK_FLAG_ANY);
        if (i >= 0) l->next_index = i;
      }
    }
  }
};

MovReader::MovReader(const std::filesystem::path& path, ReaderOptions options) : impl_(std::make_unique<Impl>()) {
  options.Validate();
  SERDP_CHECK_THROW(std::filesystem::exists(path), IoError, "no such file: ", path.string());
  impl_->path = path.string();
  impl_->opt = options;
  impl_->Open();
}
MovReader::~MovReader() = default;

const std::vector<TrackInfo>& MovReader::tracks() const { return impl_->tracks; }
const std::vector<int>& MovReader::video_tracks() const { return impl_->video_tracks; }
int MovReader::sonar_track() const { return impl_->sonar_track; }
const RecoveryInfo& MovReader::recovery() const { return impl_->recovery; }
const std::map<std::string, std::string>& MovReader::metadata() const { return impl_->metadata; }
std::optional<Sample> MovReader::Next() { return impl_->Next(); }
void MovReader::Seek(Timestamp t) { impl_->Seek(t); }
int64_t MovReader::corrupt_samples() const { return impl_->corrupt; }
int64_t MovReader::corrupt_frames() const { return impl_->corrupt_frames.load(); }
cv::Mat MovReader::Decode(const EncodedVideo& packet) {
  for (const auto& l : impl_->lanes) {
    if (l->video != packet.video || !l->deferred) continue;
    std::lock_guard lock(l->decode_mutex);
    return impl_->DecodeOrSkip(*l, packet.pkt.get(), packet.index);
  }
  throw InvalidArgument(impl_->path + ": Decode of a packet this reader did not defer");
}

}  // namespace serdp::videoencoder
