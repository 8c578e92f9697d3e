#include "ffmpeg_util.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <mutex>
#include <vector>

#include "core/error_kinds.h"

namespace serdp::videoencoder::detail {
namespace {

void LogCallback(void* avcl, int level, const char* fmt, va_list vl) {
  if (level > AV_LOG_WARNING) return;
  char line[1024];
  int print_prefix = 1;
  av_log_format_line2(avcl, level, fmt, vl, line, sizeof(line), &print_prefix);
  std::string s(line);
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
  if (s.empty()) return;
  if (level <= AV_LOG_ERROR)
    spdlog::error("ffmpeg: {}", s);
  else
    spdlog::warn("ffmpeg: {}", s);
}

}  // namespace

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
  SERDP_CHECK_THROW(ret >= 0, CantCreateError, "cannot create ", dst, ": ", AvErr(ret));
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
  SERDP_CHECK_THROW(ret >= 0, CantCreateError, "cannot create ", dst, ": ", AvErr(ret));
  AVDictionary* mo = nullptr;
  av_dict_set(&mo, "movflags", "use_metadata_tags+write_colr", 0);
  av_dict_set_int(&mo, "movie_timescale", 90000, 0);
  out->max_interleave_delta = 2 * AV_TIME_BASE;
  out->avoid_negative_ts = AVFMT_AVOID_NEG_TS_MAKE_NON_NEGATIVE;
  ret = avformat_write_header(out, &mo);
  av_dict_free(&mo);
  SERDP_CHECK_THROW(ret >= 0, WriteError, "cannot write header of ", dst, ": ", AvErr(ret));
  // Each stream's newest packet waits for the next one so its duration is exact: the demuxer
  // gives fragment samples no duration, and a zero last duration makes the edit list cut it.
  std::vector<AVPacket*> held(out->nb_streams, nullptr);
  std::vector<int64_t> last_gap(out->nb_streams, 0);
  auto release = [&](AVPacket* p) {
    const int r = av_interleaved_write_frame(out, p);
    av_packet_free(&p);
    SERDP_CHECK_THROW(r >= 0, WriteError, "writing ", dst, " failed: ", AvErr(r));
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
  SERDP_CHECK_THROW(ret >= 0, WriteError, "cannot finish ", dst, ": ", AvErr(ret));
  ret = avio_closep(&out->pb);
  SERDP_CHECK_THROW(ret >= 0, WriteError, "cannot close ", dst, ": ", AvErr(ret));
}

}  // namespace serdp::videoencoder::detail
