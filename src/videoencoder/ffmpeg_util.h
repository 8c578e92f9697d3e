#pragma once
// Private FFmpeg helpers (never included by public headers).
extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/error.h>
#include <libavutil/imgutils.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/error.h"

namespace serdp::videoencoder::detail {

inline std::string AvErr(int err) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(err, buf, sizeof(buf));
  return buf;
}

struct PacketDeleter {
  void operator()(AVPacket* p) const { av_packet_free(&p); }
};
using PacketPtr = std::unique_ptr<AVPacket, PacketDeleter>;
inline PacketPtr MakePacket() { return PacketPtr(av_packet_alloc()); }

struct FrameDeleter {
  void operator()(AVFrame* f) const { av_frame_free(&f); }
};
using FramePtr = std::unique_ptr<AVFrame, FrameDeleter>;

struct CodecCtxDeleter {
  void operator()(AVCodecContext* c) const { avcodec_free_context(&c); }
};
using CodecCtxPtr = std::unique_ptr<AVCodecContext, CodecCtxDeleter>;

struct SwsDeleter {
  void operator()(SwsContext* s) const { sws_freeContext(s); }
};
using SwsPtr = std::unique_ptr<SwsContext, SwsDeleter>;

// Routes FFmpeg's own log to spdlog once per process, each message at the level it deserves
// (ClassifyFfmpegLog): noise at debug, lost or altered data at warning with what it means.
void InstallFfmpegLogBridge();

// Where one FFmpeg log line goes: spdlog level and, for known data problems, a short sentence
// on what it means for the file (empty otherwise). `av_level` is FFmpeg's (AV_LOG_*).
struct FfmpegLogClass {
  int spdlog_level;  // spdlog::level::level_enum as int (kept int: no spdlog in this header)
  std::string meaning;
};
FfmpegLogClass ClassifyFfmpegLog(int av_level, std::string_view message);

// Stream-copies a (fragmented) MOV into a normally indexed one; drops tmcd streams (the muxer
// recreates them from each video stream's "timecode" tag). Throws IoError/FormatError.
// `video_rates`: nominal frame rate per video stream in order (for the timecode tracks); the
// rate the demuxer measures from real capture times is not a valid timecode rate.
void RemuxToIndexed(const std::string& src, const std::string& dst, const std::vector<AVRational>& video_rates);

}  // namespace serdp::videoencoder::detail
