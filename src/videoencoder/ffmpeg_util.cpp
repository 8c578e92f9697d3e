#include "ffmpeg_util.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <mutex>
#include <vector>

namespace serdp::videoencoder::detail {
namespace {

struct KnownMessage {
  std::string_view text;  // substring of FFmpeg's message
  spdlog::level::level_enum level;
  std::string_view meaning;  // empty for noise
};

// FFmpeg messages we have met, at the level they deserve. Noise says nothing a user can act
// on; the rest says a sample's data or timing was altered or lost.
constexpr KnownMessage kKnown[] = {
    // Timecode tracks at rates outside SMPTE's list (15 fps, 90000/6000): harmless.
    {"Using non-standard frame rate", spdlog::level::debug, {}},
    // The GPMF sonar track has no codec FFmpeg knows; the reader parses it itself.
    {"Could not find codec parameters for stream", spdlog::level::debug, {}},
    {"Consider increasing the value for the 'analyzeduration'", spdlog::level::debug, {}},
    {"not enough frames to estimate rate", spdlog::level::debug, {}},
    {"Estimating duration from bitrate", spdlog::level::debug, {}},
    {"is out of range", spdlog::level::warn,
     "the muxer moved a sample's decode time and dropped its pts: its timing in the file is altered"},
    {"pts has no value", spdlog::level::warn,
     "a sample was written without a presentation time: the muxer used its decode time"},
    {"non monotonically increasing dts", spdlog::level::warn,
     "samples out of time order: their timing in the file is altered"},
    {"Invalid data found", spdlog::level::warn, "a sample could not be parsed: its data is lost on this read"},
    {"error while decoding", spdlog::level::warn, "a frame could not be decoded: it is lost on this read"},
};

// FFmpeg may log one line in several calls; each thread assembles its own.
thread_local std::string t_pending;
// Set while RemuxToIndexed writes the header: the only samples muxed then are the muxer's own
// timecode samples (see there).
thread_local bool t_in_indexed_header = false;

void LogCallback(void* avcl, int level, const char* fmt, va_list vl) {
  if (level > AV_LOG_VERBOSE) return;  // FFmpeg's debug/trace: far too chatty
  if (level >= AV_LOG_INFO && !spdlog::should_log(spdlog::level::debug)) return;
  char buf[1024];
  std::vsnprintf(buf, sizeof(buf), fmt, vl);
  if (t_pending.empty() && avcl) {
    // "[mov] ..." without the context pointer FFmpeg's own prefix carries.
    const AVClass* cls = *static_cast<const AVClass* const*>(avcl);
    if (cls && cls->item_name) t_pending = std::string("[") + cls->item_name(avcl) + "] ";
  }
  t_pending += buf;
  if (t_pending.empty() || t_pending.back() != '\n') return;
  std::string s;
  s.swap(t_pending);
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
  if (s.empty()) return;
  FfmpegLogClass c = ClassifyFfmpegLog(level, s);
  if (t_in_indexed_header && c.spdlog_level == spdlog::level::warn &&
      (s.find("is out of range") != std::string::npos || s.find("pts has no value") != std::string::npos))
    c = {spdlog::level::debug, "the muxer's own timecode sample: it lands at pts 0 with its timecode intact"};
  const auto lvl = static_cast<spdlog::level::level_enum>(c.spdlog_level);
  if (c.meaning.empty())
    spdlog::log(lvl, "ffmpeg: {}", s);
  else
    spdlog::log(lvl, "ffmpeg: {} ({})", s, c.meaning);
}

}  // namespace

FfmpegLogClass ClassifyFfmpegLog(int av_level, std::string_view message) {
  for (const auto& k : kKnown)
    if (message.find(k.text) != std::string_view::npos) {
      // A data problem FFmpeg calls an error stays an error.
      auto lvl = k.level;
      if (av_level <= AV_LOG_ERROR && lvl == spdlog::level::warn) lvl = spdlog::level::err;
      return {static_cast<int>(lvl), std::string(k.meaning)};
    }
  spdlog::level::level_enum lvl = spdlog::level::debug;
  if (av_level <= AV_LOG_ERROR)
    lvl = spdlog::level::err;
  else if (av_level <= AV_LOG_WARNING)
    lvl = spdlog::level::warn;
  return {static_cast<int>(lvl), {}};
}

void InstallFfmpegLogBridge() {
  static std::once_flag once;
  std::call_once(once, [] { av_log_set_callback(LogCallback); });
}

void RemuxToIndexed(const std::string& src, const std::string& dst, const std::vector<AVRational>& video_rates) {
  AVFormatContext* in = nullptr;
  int ret = avformat_open_input(&in, src.c_str(), nullptr, nullptr);
  SERDP_CHECK_THROW(ret >= 0, IoError, "cannot reopen ", src, " for indexing: ", AvErr(ret));
  std::unique_ptr<AVFormatContext, void (*)(AVFormatContext*)> in_guard(
      in, [](AVFormatContext* c) { avformat_close_input(&c); });
  ret = avformat_find_stream_info(in, nullptr);
  SERDP_CHECK_THROW(ret >= 0, FormatError, "cannot read streams of ", src, ": ", AvErr(ret));

  AVFormatContext* out = nullptr;
  ret = avformat_alloc_output_context2(&out, nullptr, "mov", dst.c_str());
  SERDP_CHECK_THROW(ret >= 0, IoError, "cannot create ", dst, ": ", AvErr(ret));
  std::unique_ptr<AVFormatContext, void (*)(AVFormatContext*)> out_guard(out, [](AVFormatContext* c) {
    if (c->pb) avio_closep(&c->pb);
    avformat_free_context(c);
  });
  av_dict_copy(&out->metadata, in->metadata, 0);
  std::vector<int> map(in->nb_streams, -1);
  size_t video_index = 0;
  for (unsigned i = 0; i < in->nb_streams; ++i) {
    AVStream* is = in->streams[i];
    if (is->codecpar->codec_tag == MKTAG('t', 'm', 'c', 'd')) continue;
    AVStream* os = avformat_new_stream(out, nullptr);
    avcodec_parameters_copy(os->codecpar, is->codecpar);
    os->time_base = is->time_base;
    os->avg_frame_rate = is->avg_frame_rate;
    os->r_frame_rate = is->r_frame_rate;
    if (is->codecpar->codec_type == AVMEDIA_TYPE_VIDEO && video_index < video_rates.size())
      os->avg_frame_rate = os->r_frame_rate = video_rates[video_index++];
    av_dict_copy(&os->metadata, is->metadata, 0);
    map[i] = os->index;
  }
  ret = avio_open(&out->pb, dst.c_str(), AVIO_FLAG_WRITE);
  SERDP_CHECK_THROW(ret >= 0, IoError, "cannot create ", dst, ": ", AvErr(ret));
  AVDictionary* mo = nullptr;
  av_dict_set(&mo, "movflags", "use_metadata_tags+write_colr", 0);
  av_dict_set_int(&mo, "movie_timescale", 90000, 0);
  out->max_interleave_delta = 2 * AV_TIME_BASE;
  out->avoid_negative_ts = AVFMT_AVOID_NEG_TS_MAKE_NON_NEGATIVE;
  // FFmpeg 5.1 gives the timecode sample it creates for each video track (from the "timecode"
  // tag; the documented layout) a dts of time-of-day x movie_timescale, which its own range
  // check rejects past 06:37 at 90 kHz and resets to pts 0, the right value. A movie timescale
  // below 24855 would avoid that but round every track's start (edit list) by up to 20 us.
  t_in_indexed_header = true;
  ret = avformat_write_header(out, &mo);
  t_in_indexed_header = false;
  av_dict_free(&mo);
  SERDP_CHECK_THROW(ret >= 0, IoError, "cannot write header of ", dst, ": ", AvErr(ret));
  // Each stream's newest packet waits for the next one so its duration is exact: the demuxer
  // gives fragment samples no duration, and a zero last duration makes the edit list cut it.
  std::vector<AVPacket*> held(out->nb_streams, nullptr);
  std::vector<int64_t> last_gap(out->nb_streams, 0);
  auto release = [&](AVPacket* p) {
    const int r = av_interleaved_write_frame(out, p);
    av_packet_free(&p);
    SERDP_CHECK_THROW(r >= 0, IoError, "writing ", dst, " failed: ", AvErr(r));
  };
  AVPacket* pkt = av_packet_alloc();
  std::unique_ptr<AVPacket, void (*)(AVPacket*)> pkt_guard(pkt, [](AVPacket* p) { av_packet_free(&p); });
  try {
    while ((ret = av_read_frame(in, pkt)) >= 0) {
      const int o = map[static_cast<size_t>(pkt->stream_index)];
      if (o < 0) {
        av_packet_unref(pkt);
        continue;
      }
      av_packet_rescale_ts(pkt, in->streams[pkt->stream_index]->time_base, out->streams[o]->time_base);
      pkt->stream_index = o;
      pkt->pos = -1;
      const auto so = static_cast<size_t>(o);
      if (AVPacket* prev = held[so]) {
        const int64_t gap = pkt->dts - prev->dts;
        if (gap > 0) {
          prev->duration = gap;
          last_gap[so] = gap;
        }
        held[so] = nullptr;
        release(prev);
      }
      held[so] = av_packet_clone(pkt);
      av_packet_unref(pkt);
    }
    SERDP_CHECK_THROW(ret == AVERROR_EOF, IoError, "reading ", src, " failed: ", AvErr(ret));
    for (size_t i = 0; i < held.size(); ++i) {
      if (!held[i]) continue;
      if (held[i]->duration <= 0) held[i]->duration = std::max<int64_t>(1, last_gap[i]);
      AVPacket* p = held[i];
      held[i] = nullptr;
      release(p);
    }
  } catch (...) {
    for (auto*& p : held) av_packet_free(&p);
    throw;
  }
  ret = av_write_trailer(out);
  SERDP_CHECK_THROW(ret >= 0, IoError, "cannot finish ", dst, ": ", AvErr(ret));
  ret = avio_closep(&out->pb);
  SERDP_CHECK_THROW(ret >= 0, IoError, "cannot close ", dst, ": ", AvErr(ret));
}

}  // namespace serdp::videoencoder::detail
