# Stereo SLAM throughput (fps, per-stage ms; sequential, threaded, real time) against OpenCV
# SGBM_3WAY on the same rectified pair in the same run (docs/stereo.md). Not a test.
serdp_add_bench(NAME stereo_slam SRCS main.cpp LIBS serdp::input serdp::lsdslam_stereo serdp::eval)
