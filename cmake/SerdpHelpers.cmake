# serdp_add_library(NAME <lib> [SRCS ...] [PUBLIC_LIBS ...] [PRIVATE_LIBS ...] [PACKAGES ...])
#   Builds target serdp_<lib> (EXPORT_NAME <lib>, alias serdp::<lib>) from src/<lib>;
#   public headers live in include/<lib>. PACKAGES lists the find_package names the
#   installed config must look up again for this component.
# serdp_add_test(NAME <lib>/<test> SRCS ... LIBS ...)  -> one gtest executable, CTest name <lib>/<test>
# serdp_add_tool(NAME <tool> SRCS ... LIBS ...)        -> one installed executable
# serdp_add_bench(NAME <name> SRCS ... LIBS ...)       -> serdp_bench_<name> (bench/<name>/)

set_property(GLOBAL PROPERTY SERDP_COMPONENTS "")

function(serdp_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                           -Wold-style-cast -Wcast-align -Woverloaded-virtual
                                           -Wno-deprecated-enum-enum-conversion)
  if(SERDP_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

function(serdp_sanitize target)
  if(SERDP_ASAN)
    target_compile_options(${target} PUBLIC -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
    target_link_options(${target} PUBLIC -fsanitize=address,undefined)
  endif()
  if(SERDP_FUZZ)
    # Coverage for libFuzzer in every library (not only the entry point), ASan + UBSan aborting.
    target_compile_options(${target} PUBLIC -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                                            -fno-sanitize-recover=undefined)
    target_link_options(${target} PUBLIC -fsanitize=address,undefined)
  endif()
  if(SERDP_TSAN)
    target_compile_options(${target} PUBLIC -fsanitize=thread -fno-omit-frame-pointer)
    target_link_options(${target} PUBLIC -fsanitize=thread)
  endif()
endfunction()

function(serdp_add_library)
  cmake_parse_arguments(A "" "NAME" "SRCS;PUBLIC_LIBS;PRIVATE_LIBS;PACKAGES" ${ARGN})
  string(REPLACE "/" "_" id ${A_NAME})
  set(target serdp_${id})
  add_library(${target} ${A_SRCS})
  add_library(serdp::${id} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${id} OUTPUT_NAME serdp_${id})
  target_compile_features(${target} PUBLIC cxx_std_20)
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(${target} PUBLIC ${A_PUBLIC_LIBS} PRIVATE ${A_PRIVATE_LIBS})
  serdp_warnings(${target})
  serdp_sanitize(${target})
  install(TARGETS ${target} EXPORT serdpTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  if(EXISTS ${PROJECT_SOURCE_DIR}/include/${A_NAME})
    install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/${A_NAME}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/${A_NAME}
            FILES_MATCHING PATTERN "*.h")
  endif()
  set_property(GLOBAL APPEND PROPERTY SERDP_COMPONENTS ${id})
  set_property(GLOBAL PROPERTY SERDP_PACKAGES_${id} "${A_PACKAGES}")
  # Record the serdp components this one needs, so find_package pulls them in too.
  set(comp_deps "")
  foreach(l IN LISTS A_PUBLIC_LIBS A_PRIVATE_LIBS)
    if(l MATCHES "^serdp::(.+)$")
      list(APPEND comp_deps ${CMAKE_MATCH_1})
    endif()
  endforeach()
  set_property(GLOBAL PROPERTY SERDP_COMPONENT_DEPS_${id} "${comp_deps}")
endfunction()

function(serdp_add_test)
  cmake_parse_arguments(A "" "NAME;TIMEOUT" "SRCS;LIBS;LABELS" ${ARGN})
  string(REPLACE "/" "_" exe test_${A_NAME})
  add_executable(${exe} ${A_SRCS})
  target_link_libraries(${exe} PRIVATE ${A_LIBS} GTest::gtest GTest::gmock serdp_test_main)
  target_include_directories(${exe} PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/tests)
  serdp_warnings(${exe})
  serdp_sanitize(${exe})
  add_test(NAME ${A_NAME} COMMAND ${exe})
  if(NOT A_TIMEOUT)
    set(A_TIMEOUT 300)
  endif()
  # tests/test_main.cpp prints the marker only when tests were skipped and none failed, so a
  # skip is reported as skipped (never as passed) and a failure still as failed.
  set_tests_properties(${A_NAME} PROPERTIES TIMEOUT ${A_TIMEOUT}
    SKIP_REGULAR_EXPRESSION "serdp-test: SKIPPED"
    ENVIRONMENT "SERDP_SHARED_DIR=${SERDP_SHARED_DIR};SERDP_BINARY_DIR=${PROJECT_BINARY_DIR};SERDP_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
  if(A_LABELS)
    set_tests_properties(${A_NAME} PROPERTIES LABELS "${A_LABELS}")
  endif()
  if(SERDP_TSAN)
    # Same as the tsan test preset, so `ctest --test-dir build/tsan` applies the suppressions too.
    set_property(TEST ${A_NAME} APPEND PROPERTY ENVIRONMENT
      "TSAN_OPTIONS=halt_on_error=1 second_deadlock_stack=1 suppressions=${PROJECT_SOURCE_DIR}/tests/sanitizers/tsan.supp")
  endif()
endfunction()

# The executable file is always <tool>; the target is <tool>, or <tool>_tool when a library
# target of that name exists (serdp_sim the tool vs serdp_sim the library). Every tool links
# serdp_tool_common (tools/common: RunTool, Parse, ExecSibling).
function(serdp_add_tool)
  cmake_parse_arguments(A "" "NAME" "SRCS;LIBS" ${ARGN})
  set(target ${A_NAME})
  if(TARGET ${A_NAME})
    set(target ${A_NAME}_tool)
  endif()
  add_executable(${target} ${A_SRCS})
  target_link_libraries(${target} PRIVATE ${A_LIBS} serdp_tool_common CLI11::CLI11)
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/tools)
  serdp_warnings(${target})
  serdp_sanitize(${target})
  set_target_properties(${target} PROPERTIES OUTPUT_NAME ${A_NAME} RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
  install(TARGETS ${target} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endfunction()

# serdp_add_bench(NAME <name> SRCS ... LIBS ... [TOOL <tool target>])
#   -> executable serdp_bench_<name> in bin/ beside the tools (installed with them), built from
#   bench/<name>/. TOOL: a tool whose --bench runs this benchmark (tools::ExecSibling); building
#   the tool builds the benchmark.
function(serdp_add_bench)
  cmake_parse_arguments(A "" "NAME;TOOL" "SRCS;LIBS" ${ARGN})
  set(target serdp_bench_${A_NAME})
  add_executable(${target} ${A_SRCS})
  target_link_libraries(${target} PRIVATE ${A_LIBS} serdp_tool_common CLI11::CLI11)
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/tools ${PROJECT_SOURCE_DIR}/bench)
  serdp_warnings(${target})
  serdp_sanitize(${target})
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
  install(TARGETS ${target} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  if(A_TOOL AND TARGET ${A_TOOL})
    add_dependencies(${A_TOOL} ${target})
  endif()
endfunction()
