# Stereo front end for LSD-SLAM. For now core + OpenCV + TBB only; serdp::lsdslam joins
# once the depth-filter integration lands.
serdp_add_library(NAME lsdslam/stereo
  SRCS calibration_io.cpp rectifier.cpp disparity.cpp depth.cpp pfm.cpp
  PUBLIC_LIBS serdp::core opencv_core
  PRIVATE_LIBS opencv_imgproc opencv_calib3d TBB::tbb spdlog::spdlog
  PACKAGES OpenCV)
# Census costs are popcounts: use the instruction where the CPU family always has it; -O3
# so GCC vectorises the census compare loops (-O2 uses the very-cheap vectoriser model).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set_source_files_properties(disparity.cpp PROPERTIES COMPILE_OPTIONS "-mpopcnt;-O3")
endif()
