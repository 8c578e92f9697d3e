serdp_add_test(NAME calib/camera_sonar SRCS camera_sonar_test.cpp LIBS serdp::calib opencv_calib3d)
serdp_add_test(NAME calib/stereo SRCS stereo_test.cpp LIBS serdp::calib opencv_core)
