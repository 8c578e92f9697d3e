# Tracking / mapping speed on an orbit rendered by scene.h (docs/lsdslam.md). Not a test.
serdp_add_bench(NAME lsdslam SRCS main.cpp LIBS serdp::lsdslam spdlog::spdlog)
