serdp_add_tool(NAME lsd_slam_cli SRCS main.cpp LIBS serdp::fusion serdp::input serdp::ros_export serdp::station serdp::lsdslam_stereo serdp::lsdslam serdp::eval serdp::core spdlog::spdlog)
