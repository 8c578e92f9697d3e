# The operator's station (libstation) through serdp_recorder --sim --ui: its HTTP API, its
# security rules, a stalled WebSocket client, and the page in headless Chromium (screenshot in
# build/<preset>/tests/station/browser/station.png).
find_package(Python3 COMPONENTS Interpreter REQUIRED)
foreach(t api security slow_client browser player slam_view fuse)
  add_test(NAME station/${t} COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/station_test.py ${t}
           ${PROJECT_BINARY_DIR}/bin ${CMAKE_CURRENT_BINARY_DIR}/${t})
  set_tests_properties(station/${t} PROPERTIES TIMEOUT 180 PROCESSORS 2)
endforeach()
# --sim-head-sonar renders slowly: on a loaded box the first voxels take a while.
set_tests_properties(station/fuse PROPERTIES TIMEOUT 300)
serdp_add_test(NAME station/options SRCS options_test.cpp LIBS serdp::station serdp::core TIMEOUT 60)
