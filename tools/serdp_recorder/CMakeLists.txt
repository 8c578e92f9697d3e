# --bench runs serdp_bench_recorder (bench/recorder).
# serdp_recorder: flags -> recorder::Recorder (library serdp::recorder) -> JSON summary.
# The target is serdp_recorder_tool (serdp_recorder is the library); the file stays serdp_recorder.
if(NOT TARGET serdp::recorder)
  message(STATUS "serdp_recorder: skipped (needs the recorder library)")
  return()
endif()
serdp_add_tool(NAME serdp_recorder SRCS main.cpp
  LIBS serdp::recorder serdp::station serdp::sim serdp::blackmagic serdp::core spdlog::spdlog opencv_imgproc Threads::Threads)
