# librecorder: capture -> encode -> mux pipeline and its supervisor (serdp_recorder is a thin
# front end). Above sim (the embedded head), input (ROS recordings as cameras), videoencoder,
# blackmagic and oculus.
serdp_add_library(NAME recorder
  SRCS options.cpp summary.cpp camera_source.cpp recording_source.cpp pipeline.cpp sim_head.cpp supervisor.cpp finish.cpp live.cpp
  PUBLIC_LIBS serdp::blackmagic serdp::oculus serdp::core opencv_core
  PRIVATE_LIBS serdp::input serdp::sim serdp::videoencoder spdlog::spdlog opencv_imgproc opencv_highgui Threads::Threads
  PACKAGES OpenCV spdlog Threads)
