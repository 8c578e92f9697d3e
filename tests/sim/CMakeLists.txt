serdp_add_test(NAME sim/camera SRCS camera_test.cpp LIBS serdp::sim opencv_imgproc TIMEOUT 120)
serdp_add_test(NAME sim/sonar SRCS sonar_test.cpp LIBS serdp::sim Threads::Threads TIMEOUT 120)
serdp_add_test(NAME sim/dataset SRCS dataset_test.cpp LIBS serdp::sim opencv_imgcodecs TIMEOUT 180)
serdp_add_test(NAME sim/scene SRCS scene_test.cpp LIBS serdp::sim TIMEOUT 120)
