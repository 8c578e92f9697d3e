# The input layer: opens recordings and data sets and yields time-ordered frames and pings
# (docs/architecture.md). Below the algorithm libraries, above the readers it wraps.
serdp_add_library(NAME input
  SRCS input.cpp file_input.cpp track_pairer.cpp mov_input.cpp mcap_input.cpp bag_input.cpp ros_common.cpp euroc_input.cpp stereo_source.cpp stereo_feed.cpp
  PUBLIC_LIBS serdp::core serdp::oculus opencv_core
  PRIVATE_LIBS serdp::videoencoder serdp::blackmagic serdp::ros opencv_imgproc opencv_imgcodecs spdlog::spdlog
  PACKAGES OpenCV spdlog)
