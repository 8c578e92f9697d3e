serdp_add_library(NAME fusion
  SRCS voxel_grid.cpp sonar_fusion.cpp visual_fusion.cpp surface.cpp oculus_adapter.cpp pipeline.cpp scale_check.cpp
  PUBLIC_LIBS serdp::core serdp::oculus serdp::input Eigen3::Eigen
  PRIVATE_LIBS serdp::lsdslam_stereo opencv_core TBB::tbb spdlog::spdlog
  PACKAGES Eigen3 TBB OpenCV)
