# videoencoder: multi-track QuickTime writer/reader (ProRes + gpmd sonar). FFmpeg stays private.
set(_ve_public_libs serdp::core opencv_core)
if(FALSE AND TARGET serdp::oculus)
  list(APPEND _ve_public_libs serdp::oculus)
endif()
serdp_add_library(NAME videoencoder
  SRCS gpmf.cpp writer.cpp ffmpeg_util.cpp mov_boxes.cpp reader.cpp
  PUBLIC_LIBS ${_ve_public_libs}
  PRIVATE_LIBS PkgConfig::FFMPEG spdlog::spdlog Threads::Threads opencv_imgproc
  PACKAGES OpenCV FFMPEG Threads)
