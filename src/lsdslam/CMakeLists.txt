serdp_add_library(NAME lsdslam
  SRCS frame.cpp tracker.cpp se3_tracker.cpp depth_map.cpp pose_graph.cpp point_cloud.cpp options.cpp slam_system.cpp slam_tracking.cpp
       slam_mapping.cpp slam_reactivation.cpp slam_relocalization.cpp slam_constraints.cpp slam_threads.cpp health.cpp
  PUBLIC_LIBS serdp::core Eigen3::Eigen opencv_core
  PRIVATE_LIBS TBB::tbb Ceres::ceres spdlog::spdlog
  PACKAGES Eigen3 OpenCV TBB Ceres spdlog)
# The tracking inner loops are written 4-wide (Eigen packets); -O3 lets GCC unroll the
# fixed-size accumulation loops (-O2 keeps the accumulators in memory) and vectorise the
# pyramid/gradient and depth-map window loops (-O2 uses GCC's very-cheap vectoriser model).
set_source_files_properties(se3_tracker.cpp frame.cpp depth_map.cpp PROPERTIES COMPILE_OPTIONS "-O3")
