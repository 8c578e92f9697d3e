# serdp's dense matcher against OpenCV SGBM_3WAY, same pairs, same run (docs/stereo.md). Not a test.
serdp_add_bench(NAME matcher SRCS main.cpp LIBS serdp::lsdslam_stereo serdp::sim opencv_imgcodecs)
