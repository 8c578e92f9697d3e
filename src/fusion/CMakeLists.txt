serdp_add_library(NAME fusion
  SRCS voxel_grid.cpp sonar_fusion.cpp visual_fusion.cpp surface.cpp oculus_adapter.cpp
  PUBLIC_LIBS serdp::core serdp::oculus Eigen3::Eigen
  PRIVATE_LIBS TBB::tbb
  PACKAGES Eigen3 TBB)
