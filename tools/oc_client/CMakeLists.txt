# --bench runs serdp_bench_oculus (bench/oculus).
serdp_add_tool(NAME oc_client SRCS main.cpp LIBS serdp::oculus serdp::core spdlog::spdlog)
