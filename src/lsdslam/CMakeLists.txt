serdp_add_library(NAME lsdslam
  SRCS frame.cpp tracker.cpp depth_map.cpp pose_graph.cpp point_cloud.cpp options.cpp slam_system.cpp
  PUBLIC_LIBS serdp::core Eigen3::Eigen opencv_core
  PRIVATE_LIBS TBB::tbb Ceres::ceres spdlog::spdlog
  PACKAGES Eigen3 OpenCV TBB Ceres spdlog)
