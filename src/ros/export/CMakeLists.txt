# A recording as MCAP with ROS 2 messages (docs/ros.md): reads input::Open samples, writes
# through serdp::ros. Above input.
serdp_add_library(NAME ros/export
  SRCS export.cpp results.cpp
  PUBLIC_LIBS serdp::input serdp::ros serdp::core
  PRIVATE_LIBS opencv_calib3d opencv_imgcodecs spdlog::spdlog
  PACKAGES OpenCV spdlog)
