# serdp_tool_common: what every tool and benchmark shares (serdp_add_tool / serdp_add_bench
# link it): RunTool (one error -> exit code map, one stderr line), CLI11 parsing, running a
# sibling executable (a tool's --bench runs bench/<name> from the same bin folder), SIGINT /
# SIGTERM as a stop token (signals.h).
add_library(serdp_tool_common STATIC run_tool.cpp signals.cpp sibling.cpp)
target_link_libraries(serdp_tool_common PUBLIC serdp::core CLI11::CLI11 PRIVATE spdlog::spdlog Threads::Threads)
target_include_directories(serdp_tool_common PUBLIC ${PROJECT_SOURCE_DIR}/tools)
target_compile_features(serdp_tool_common PUBLIC cxx_std_20)
serdp_warnings(serdp_tool_common)
serdp_sanitize(serdp_tool_common)
