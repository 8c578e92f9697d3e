# The writer / extraction benchmark is bench/videoencoder (serdp_bench_videoencoder).
serdp_add_tool(NAME serdp_player SRCS main.cpp LIBS serdp::videoencoder serdp::input serdp::ros_export serdp::ros serdp::station serdp::core opencv_highgui spdlog::spdlog)
