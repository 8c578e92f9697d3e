# Fuzz harnesses (harness.h). In the suite, fuzz/replay runs every committed seed input
# (corpus/<target>/) and every regression input of an earlier finding (regressions/<target>/)
# through them. With SERDP_FUZZ (preset fuzz, clang; scripts/fuzz) each target is also a
# libFuzzer executable fuzz_<target>, and every library is built with coverage + ASan/UBSan.
add_library(serdp_fuzz_harness STATIC harness_core.cpp harness_mov.cpp harness_protocols.cpp)
target_link_libraries(serdp_fuzz_harness PUBLIC serdp::core serdp::eval serdp::videoencoder serdp::oculus serdp::bmsdi)
target_include_directories(serdp_fuzz_harness PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} PRIVATE ${PROJECT_SOURCE_DIR}/src)
serdp_warnings(serdp_fuzz_harness)
serdp_sanitize(serdp_fuzz_harness)

serdp_add_test(NAME fuzz/replay SRCS replay_test.cpp LIBS serdp_fuzz_harness TIMEOUT 120)
set_property(TEST fuzz/replay APPEND PROPERTY ENVIRONMENT "SERDP_FUZZ_DIR=${CMAKE_CURRENT_SOURCE_DIR}")

if(SERDP_FUZZ AND CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  set(_targets oculus bmsdi calibration euroc_csv trajectory mov)
  set(_harnesses FuzzOculus FuzzBmsdi FuzzCalibration FuzzEurocCsv FuzzTrajectory FuzzMov)
  foreach(t h IN ZIP_LISTS _targets _harnesses)
    add_executable(fuzz_${t} fuzz_main.cpp)
    target_compile_definitions(fuzz_${t} PRIVATE SERDP_FUZZ_HARNESS=${h})
    target_link_libraries(fuzz_${t} PRIVATE serdp_fuzz_harness)
    target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()
