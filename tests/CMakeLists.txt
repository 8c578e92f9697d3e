add_library(serdp_test_main STATIC test_main.cpp test_util.cpp)
target_link_libraries(serdp_test_main PUBLIC GTest::gtest serdp::core)
target_include_directories(serdp_test_main PUBLIC ${PROJECT_SOURCE_DIR}/tests)
# test::SimDataset (test_util_sim.h), for the tests that write a tiny sim data set.
if(TARGET serdp::sim)
  add_library(serdp_test_sim STATIC test_util_sim.cpp)
  target_link_libraries(serdp_test_sim PUBLIC serdp_test_main serdp::sim)
endif()

# One folder per library (tests/<lib>/CMakeLists.txt); CTest names are <lib>/<test>.
file(GLOB _test_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT _test_dirs)
foreach(dir IN LISTS _test_dirs)
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
