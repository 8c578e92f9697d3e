# CLI contract of every tool (docs/cli.md): --help, unknown flag, missing input, uncreatable
# output, malformed input -> the exact exit code and one stderr line `<tool>: error: ...`.
# The tools are run from build/bin (SERDP_BINARY_DIR); error_map checks the map in-process.
add_library(serdp_test_cli STATIC cli.cpp)
target_link_libraries(serdp_test_cli PUBLIC serdp_test_main GTest::gtest)
target_include_directories(serdp_test_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
serdp_warnings(serdp_test_cli)

serdp_add_test(NAME tools/error_map SRCS error_map_test.cpp dcheck_test.cpp dcheck_off.cpp LIBS serdp::core serdp::bmsdi serdp_tool_common)
serdp_add_test(NAME tools/protocol_tools SRCS protocol_tools_test.cpp LIBS serdp_test_cli)
serdp_add_test(NAME tools/dataset_tools SRCS dataset_tools_test.cpp LIBS serdp_test_cli serdp::videoencoder serdp::core)
serdp_add_test(NAME tools/reliability SRCS reliability_test.cpp LIBS serdp_test_cli serdp::videoencoder serdp::core)
if(SERDP_BUILD_BENCH)
  serdp_add_test(NAME tools/bench_cli SRCS bench_cli_test.cpp LIBS serdp_test_cli)
endif()
