serdp_add_tool(NAME serdp_player SRCS main.cpp LIBS serdp::videoencoder serdp::core opencv_highgui spdlog::spdlog)
# Benchmark (not in the test suite): writer and PNG extraction vs the ffmpeg CLI.
serdp_add_tool(NAME serdp_videoencoder_bench SRCS bench.cpp LIBS serdp::videoencoder serdp::core spdlog::spdlog)
