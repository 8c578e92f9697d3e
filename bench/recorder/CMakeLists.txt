# The recording pipeline's sustained rates and encode throughput vs the ffmpeg CLI (docs/recorder.md).
if(NOT TARGET serdp::recorder)
  return()
endif()
serdp_add_bench(NAME recorder SRCS main.cpp bench.cpp
  LIBS serdp::recorder serdp::station serdp::sim serdp::blackmagic serdp::core spdlog::spdlog opencv_imgproc Boost::headers Threads::Threads
  TOOL serdp_recorder_tool)
