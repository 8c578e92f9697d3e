serdp_add_tool(NAME serdp_fuse SRCS main.cpp LIBS serdp::fusion serdp::oculus serdp::core spdlog::spdlog)
