# Benchmark: renders an orbit with the lsdslam test renderer (tests/lsdslam/test_scene.h) and
# times the system. Not part of the test suite.
serdp_add_tool(NAME lsdslam_bench SRCS main.cpp LIBS serdp::lsdslam spdlog::spdlog)
target_include_directories(lsdslam_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/lsdslam)
