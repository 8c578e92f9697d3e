# Benchmarks: one folder per benchmark (bench/<name>/CMakeLists.txt calling serdp_add_bench),
# one executable serdp_bench_<name> in bin/ beside the tools. Each prints its result against a
# peer measured in the same run (a ratio). Not part of the test suite; run them with
# scripts/bench [NAME...]. Guarded by SERDP_BUILD_BENCH (top-level CMakeLists.txt).
if(NOT TARGET serdp_tool_common)
  add_subdirectory(${PROJECT_SOURCE_DIR}/tools/common ${PROJECT_BINARY_DIR}/tools/common)
endif()
file(GLOB _bench_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT _bench_dirs)
foreach(dir IN LISTS _bench_dirs)
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
