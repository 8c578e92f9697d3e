serdp_add_tool(NAME serdp_stereo SRCS main.cpp LIBS serdp::lsdslam_stereo serdp::core opencv_imgcodecs)
