# videoencoder: multi-track QuickTime writer/reader (ProRes + gpmd sonar). FFmpeg stays private.
serdp_add_library(NAME videoencoder
  SRCS gpmf.cpp writer.cpp ffmpeg_util.cpp mov_boxes.cpp reader.cpp extract.cpp
  PUBLIC_LIBS serdp::core serdp::oculus opencv_core
  PRIVATE_LIBS PkgConfig::FFMPEG spdlog::spdlog Threads::Threads opencv_imgproc opencv_imgcodecs
  PACKAGES OpenCV FFMPEG Threads)
