# serdp_recorder: the pipeline is a tool-internal library so tests/recorder can drive it.
if(NOT (TARGET serdp::blackmagic AND TARGET serdp::videoencoder AND TARGET serdp::oculus AND TARGET serdp::sim))
  message(STATUS "serdp_recorder: skipped (needs blackmagic, videoencoder, oculus, sim)")
  return()
endif()
add_library(serdp_recorder_pipeline STATIC recorder.cpp bench.cpp)
target_link_libraries(serdp_recorder_pipeline
  PUBLIC serdp::blackmagic serdp::videoencoder serdp::oculus serdp::sim serdp::core opencv_core
  PRIVATE spdlog::spdlog opencv_imgproc opencv_highgui opencv_imgcodecs Threads::Threads)
target_include_directories(serdp_recorder_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/include)
target_compile_features(serdp_recorder_pipeline PUBLIC cxx_std_20)
serdp_warnings(serdp_recorder_pipeline)
serdp_sanitize(serdp_recorder_pipeline)
serdp_add_tool(NAME serdp_recorder SRCS main.cpp LIBS serdp_recorder_pipeline serdp::core spdlog::spdlog Threads::Threads)
