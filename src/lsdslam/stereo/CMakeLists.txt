# Stereo front end for LSD-SLAM (rectification, matching, depth measurements) and the metric
# stereo SLAM built on serdp::lsdslam; it takes frames (its inputs are serdp::input).
serdp_add_library(NAME lsdslam/stereo
  SRCS rectifier.cpp census.cpp disparity.cpp sgm.cpp sgm_sse2.cpp sgm_avx2.cpp depth.cpp pfm.cpp illumination.cpp stereo_slam.cpp two_view_init.cpp
  PUBLIC_LIBS serdp::core serdp::lsdslam opencv_core
  PRIVATE_LIBS opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_video TBB::tbb spdlog::spdlog
  PACKAGES OpenCV)
# Census costs are popcounts: use the instruction where the CPU family always has it; -O3
# so GCC vectorises the census compare loops (-O2 uses the very-cheap vectoriser model).
# The SGM kernels exist for SSE2 and AVX2; sgm.cpp picks one at run time.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set_source_files_properties(census.cpp disparity.cpp sgm.cpp sgm_sse2.cpp PROPERTIES COMPILE_OPTIONS "-mpopcnt;-O3")
  set_source_files_properties(sgm_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mpopcnt;-O3")
endif()
