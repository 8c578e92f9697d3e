serdp_add_tool(NAME oc_client SRCS main.cpp bench.cpp LIBS serdp::oculus serdp::core spdlog::spdlog)
