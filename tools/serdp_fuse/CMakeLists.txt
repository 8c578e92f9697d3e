serdp_add_tool(NAME serdp_fuse SRCS main.cpp LIBS serdp::fusion serdp::ros_export serdp::oculus serdp::core spdlog::spdlog)
