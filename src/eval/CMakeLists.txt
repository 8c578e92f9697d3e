serdp_add_library(NAME eval
  SRCS pose_track.cpp association.cpp alignment.cpp metrics.cpp plot.cpp report.cpp
  PUBLIC_LIBS serdp::core Eigen3::Eigen
  PRIVATE_LIBS spdlog::spdlog opencv_core opencv_imgproc opencv_imgcodecs
  PACKAGES Eigen3)
