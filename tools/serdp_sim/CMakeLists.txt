serdp_add_tool(NAME serdp_sim SRCS main.cpp LIBS serdp::sim serdp::core spdlog::spdlog)
