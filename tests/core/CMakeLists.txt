serdp_add_test(NAME core/bounded_queue SRCS bounded_queue_test.cpp LIBS serdp::core)
serdp_add_test(NAME core/camera SRCS camera_test.cpp LIBS serdp::core)
serdp_add_test(NAME core/formats SRCS formats_test.cpp LIBS serdp::core)
serdp_add_test(NAME core/json_ply SRCS json_ply_test.cpp LIBS serdp::core opencv_core)
