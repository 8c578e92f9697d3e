// Files we did not write: a plain ProRes .mov from the ffmpeg CLI, a file in the original
// UW-APL layout (sonar gpmd at stream 0, video at 1 and 2, frame-counter pts, no titles), and
// things that are not QuickTime at all.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <fstream>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

#include "core/error.h"
#include "ve_test_util.h"
#include "videoencoder/gpmf.h"
#include "videoencoder/reader.h"

namespace serdp::videoencoder {
namespace {

TEST(Foreign, FfmpegCliProresMov) {
  const auto dir = test::TempDir();
  const auto path = dir / "plain.mov";
  ASSERT_EQ(test::RunCommand("ffmpeg -v error -y -f lavfi -i testsrc=size=160x120:rate=25 -frames:v 10 -c:v prores_ks "
                             "-profile:v 3 " +
                             path.string()),
            0);
  ASSERT_EQ(test::RunCommand("ffmpeg -v error -y -i " + path.string() + " -frames:v 1 " + (dir / "f0.png").string()),
            0);
  MovReader r(path);
  ASSERT_EQ(r.video_tracks().size(), 1u);
  const auto& t = r.tracks()[static_cast<size_t>(r.video_tracks()[0])];
  EXPECT_EQ(t.role, "cam0");
  EXPECT_EQ(t.codec_tag, "apch");
  EXPECT_EQ(t.sample_count, 10);
  EXPECT_NEAR(t.frame_rate, 25.0, 1e-6);
  EXPECT_EQ(r.sonar_track(), -1);
  int n = 0;
  while (auto s = r.Next()) {
    auto& v = std::get<VideoSample>(*s);
    EXPECT_NEAR(v.pts.seconds(), n * 0.04, 1e-6);
    if (n == 0) {
      const cv::Mat ref = cv::imread((dir / "f0.png").string());
      EXPECT_GE(testing::Psnr(v.image, ref), 35.0) << "our decode differs from ffmpeg's";
    }
    ++n;
  }
  EXPECT_EQ(n, 10);
}

// Writes the original recorder's layout with libavformat directly, like the original code did.
void WriteOriginalLayout(const std::string& path, const std::vector<std::shared_ptr<const std::vector<uint8_t>>>& pings,
                         int frames) {
  AVFormatContext* fmt = nullptr;
  ASSERT_GE(avformat_alloc_output_context2(&fmt, nullptr, "mov", path.c_str()), 0);
  AVStream* data = avformat_new_stream(fmt, nullptr);  // constructed first -> stream 0
  data->codecpar->codec_type = AVMEDIA_TYPE_DATA;
  data->codecpar->codec_id = AV_CODEC_ID_BIN_DATA;
  data->codecpar->codec_tag = MKTAG('g', 'p', 'm', 'd');
  data->time_base = {1, 1000000};
  const AVCodec* codec = avcodec_find_encoder_by_name("prores_ks");
  AVCodecContext* enc[2];
  AVStream* vs[2];
  for (int k = 0; k < 2; ++k) {
    enc[k] = avcodec_alloc_context3(codec);
    enc[k]->width = 160;
    enc[k]->height = 120;
    enc[k]->pix_fmt = AV_PIX_FMT_YUV422P10LE;
    enc[k]->time_base = {100, 2997};
    enc[k]->framerate = {2997, 100};
    enc[k]->profile = 2;
    av_opt_set(enc[k]->priv_data, "profile", "standard", 0);
    ASSERT_GE(avcodec_open2(enc[k], codec, nullptr), 0);
    vs[k] = avformat_new_stream(fmt, nullptr);
    avcodec_parameters_from_context(vs[k]->codecpar, enc[k]);
    vs[k]->time_base = enc[k]->time_base;
    vs[k]->avg_frame_rate = vs[k]->r_frame_rate = enc[k]->framerate;
  }
  av_dict_set(&fmt->metadata, "timecode", "05:23:02.00", 0);
  ASSERT_GE(avio_open(&fmt->pb, path.c_str(), AVIO_FLAG_WRITE), 0);
  ASSERT_GE(avformat_write_header(fmt, nullptr), 0);
  SwsContext* sws = sws_getContext(160, 120, AV_PIX_FMT_BGR24, 160, 120, AV_PIX_FMT_YUV422P10LE, SWS_BICUBIC, nullptr,
                                   nullptr, nullptr);
  AVFrame* frame = av_frame_alloc();
  frame->format = AV_PIX_FMT_YUV422P10LE;
  frame->width = 160;
  frame->height = 120;
  ASSERT_GE(av_frame_get_buffer(frame, 0), 0);
  AVPacket* pkt = av_packet_alloc();
  GpmfSonarEncoder gpmf;
  size_t next_ping = 0;
  for (int i = 0; i < frames; ++i) {
    for (int k = 0; k < 2; ++k) {
      // Left bright, right dark, so a swapped assignment shows.
      cv::Mat img(120, 160, CV_8UC3, k == 0 ? cv::Scalar(200, 200, 200) : cv::Scalar(40, 40, 40));
      const uint8_t* src[4] = {img.data, nullptr, nullptr, nullptr};
      const int stride[4] = {static_cast<int>(img.step[0]), 0, 0, 0};
      ASSERT_GE(av_frame_make_writable(frame), 0);
      sws_scale(sws, src, stride, 0, 120, frame->data, frame->linesize);
      frame->pts = i;  // the original's frame counter
      ASSERT_GE(avcodec_send_frame(enc[k], frame), 0);
      while (avcodec_receive_packet(enc[k], pkt) == 0) {
        av_packet_rescale_ts(pkt, enc[k]->time_base, vs[k]->time_base);
        pkt->stream_index = vs[k]->index;
        ASSERT_GE(av_interleaved_write_frame(fmt, pkt), 0);
      }
    }
    if (i % 3 == 0 && next_ping < pings.size()) {
      const auto payload = gpmf.Encode(*pings[next_ping], 1600000000000000ull + i * 100000ull);
      ASSERT_GE(av_new_packet(pkt, static_cast<int>(payload.size())), 0);
      std::memcpy(pkt->data, payload.data(), payload.size());
      pkt->pts = pkt->dts = static_cast<int64_t>(next_ping) * 100000 + 1000;  // µs since "construction"
      pkt->stream_index = 0;
      ASSERT_GE(av_interleaved_write_frame(fmt, pkt), 0);
      ++next_ping;
    }
  }
  for (int k = 0; k < 2; ++k) {
    avcodec_send_frame(enc[k], nullptr);
    while (avcodec_receive_packet(enc[k], pkt) == 0) {
      av_packet_rescale_ts(pkt, enc[k]->time_base, vs[k]->time_base);
      pkt->stream_index = vs[k]->index;
      ASSERT_GE(av_interleaved_write_frame(fmt, pkt), 0);
    }
    avcodec_free_context(&enc[k]);
  }
  ASSERT_GE(av_write_trailer(fmt), 0);
  avio_closep(&fmt->pb);
  avformat_free_context(fmt);
  av_packet_free(&pkt);
  av_frame_free(&frame);
  sws_freeContext(sws);
}

TEST(Foreign, OriginalLayoutSonarAtStreamZero) {
  const auto path = test::TempDir() / "original.mov";
  std::vector<std::shared_ptr<const std::vector<uint8_t>>> pings;
  if (const auto f = test::OptionalSharedFile("oculus/one_ping_8bit.raw"); !f.empty())
    pings.push_back(testing::ReadFileBytes(f));
  for (int i = 0; i < 6; ++i) pings.push_back(testing::Blob(400 + 4 * static_cast<size_t>(i), i));
  WriteOriginalLayout(path.string(), pings, 30);
  MovReader r(path);
  ASSERT_EQ(r.video_tracks().size(), 2u);
  EXPECT_EQ(r.sonar_track(), 0);
  EXPECT_EQ(r.tracks()[0].codec_tag, "gpmd");
  const auto& left = r.tracks()[static_cast<size_t>(r.video_tracks()[0])];
  const auto& right = r.tracks()[static_cast<size_t>(r.video_tracks()[1])];
  EXPECT_EQ(left.stream_index, 1);
  EXPECT_EQ(left.role, "left");
  EXPECT_EQ(right.stream_index, 2);
  EXPECT_EQ(right.role, "right");
  EXPECT_EQ(left.codec_tag, "apcn");
  EXPECT_EQ(left.sample_count, 30);
  EXPECT_NEAR(left.frame_rate, 29.97, 0.01);
  size_t got_pings = 0;
  int frames[2] = {0, 0};
  while (auto s = r.Next()) {
    if (auto* v = std::get_if<VideoSample>(&*s)) {
      const double mean = cv::mean(v->image)[0];
      EXPECT_NEAR(mean, v->track == 0 ? 200 : 40, 4) << "left/right swapped?";
      ++frames[v->track];
    } else {
      const auto& p = std::get<SonarSample>(*s);
      ASSERT_LT(got_pings, pings.size());
      EXPECT_TRUE(*p.bytes == *pings[got_pings]);
      ++got_pings;
    }
  }
  EXPECT_EQ(got_pings, pings.size());
  EXPECT_EQ(frames[0], 30);
  EXPECT_EQ(frames[1], 30);
}

TEST(Foreign, NotQuickTimeGivesClearErrors) {
  const auto dir = test::TempDir();
  {
    std::ofstream(dir / "text.mov") << "this is not a movie, just some text long enough\n";
    std::ofstream(dir / "empty.mov");
  }
  cv::imwrite((dir / "image.png").string(), cv::Mat(8, 8, CV_8UC3, cv::Scalar(1, 2, 3)));
  for (const char* name : {"text.mov", "empty.mov", "image.png"}) {
    try {
      MovReader r(dir / name);
      ADD_FAILURE() << name << " opened";
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(MovReader(dir / "missing.mov"), IoError);
  // An original (unfragmented) recording that died before close has no index.
  const auto orig = dir / "orig.mov";
  WriteOriginalLayout(orig.string(), {testing::Blob(100, 1)}, 5);
  std::filesystem::copy_file(orig, dir / "died.mov");
  std::filesystem::resize_file(dir / "died.mov", std::filesystem::file_size(orig) - 1500);  // moov cut
  try {
    MovReader r(dir / "died.mov");
    ADD_FAILURE() << "died.mov opened";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("moov"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace serdp::videoencoder
