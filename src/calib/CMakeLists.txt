serdp_add_library(NAME calib
  SRCS board.cpp stereo.cpp camera_sonar.cpp projection.cpp sequence.cpp sim_dataset.cpp mov_sequence.cpp
  PUBLIC_LIBS serdp::core serdp::oculus serdp::input opencv_core Eigen3::Eigen
  PRIVATE_LIBS opencv_imgproc opencv_calib3d opencv_imgcodecs Ceres::ceres spdlog::spdlog
  PACKAGES OpenCV Eigen3 Ceres spdlog)
