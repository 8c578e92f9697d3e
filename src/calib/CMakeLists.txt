serdp_add_library(NAME calib
  SRCS board.cpp stereo.cpp camera_sonar.cpp projection.cpp sim_dataset.cpp mov_sequence.cpp
  PUBLIC_LIBS serdp::core serdp::oculus opencv_core Eigen3::Eigen
  PRIVATE_LIBS serdp::videoencoder opencv_imgproc opencv_calib3d opencv_imgcodecs Ceres::ceres spdlog::spdlog
  PACKAGES OpenCV Eigen3 Ceres spdlog)
