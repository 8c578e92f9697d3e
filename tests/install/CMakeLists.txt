# install/find_package: install this build tree into a scratch prefix, then configure, build and
# run a tiny downstream project (downstream/) that does find_package(serdp COMPONENTS bmsdi).
# Needs the whole tree built first (cmake --install installs every target).
add_test(NAME install/find_package
  COMMAND ${CMAKE_COMMAND}
    -DSERDP_BINARY_DIR=${PROJECT_BINARY_DIR}
    -DSERDP_CMAKE=${CMAKE_COMMAND}
    -DSERDP_GENERATOR=${CMAKE_GENERATOR}
    -DSERDP_CXX_COMPILER=${CMAKE_CXX_COMPILER}
    -DSERDP_BUILD_TYPE=${CMAKE_BUILD_TYPE}
    -DDOWNSTREAM_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/downstream
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/find_package
    -P ${CMAKE_CURRENT_SOURCE_DIR}/find_package_test.cmake)
set_tests_properties(install/find_package PROPERTIES TIMEOUT 300 LABELS install)
