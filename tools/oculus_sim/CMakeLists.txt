serdp_add_tool(NAME oculus_sim SRCS main.cpp LIBS serdp::oculus serdp::core spdlog::spdlog Threads::Threads)
