# Stereo front end for LSD-SLAM (rectification, matching, depth measurements) and the metric
# stereo SLAM built on serdp::lsdslam; it takes frames (its inputs are serdp::input).
serdp_add_library(NAME lsdslam/stereo
  SRCS rectifier.cpp disparity.cpp depth.cpp pfm.cpp stereo_slam.cpp
  PUBLIC_LIBS serdp::core serdp::lsdslam opencv_core
  PRIVATE_LIBS opencv_imgproc opencv_imgcodecs opencv_calib3d TBB::tbb spdlog::spdlog
  PACKAGES OpenCV)
# Census costs are popcounts: use the instruction where the CPU family always has it; -O3
# so GCC vectorises the census compare loops (-O2 uses the very-cheap vectoriser model).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set_source_files_properties(disparity.cpp PROPERTIES COMPILE_OPTIONS "-mpopcnt;-O3")
endif()
