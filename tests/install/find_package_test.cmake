# Script for the install/find_package test (cmake -P). Inputs (all -D): SERDP_BINARY_DIR,
# SERDP_CMAKE, SERDP_GENERATOR, SERDP_CXX_COMPILER, SERDP_BUILD_TYPE, DOWNSTREAM_SOURCE, WORK_DIR.
foreach(v SERDP_BINARY_DIR SERDP_CMAKE SERDP_GENERATOR DOWNSTREAM_SOURCE WORK_DIR)
  if(NOT DEFINED ${v} OR "${${v}}" STREQUAL "")
    message(FATAL_ERROR "find_package_test: -D${v}=... is required")
  endif()
endforeach()
if(NOT SERDP_BUILD_TYPE)
  set(SERDP_BUILD_TYPE Release)
endif()

set(prefix ${WORK_DIR}/prefix)
set(build ${WORK_DIR}/build)
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})

function(run step)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "find_package_test: ${step} failed (${rc})\n${out}\n${err}")
  endif()
  set(step_output "${out}" PARENT_SCOPE)
endfunction()

run("install" ${SERDP_CMAKE} --install ${SERDP_BINARY_DIR} --prefix ${prefix})
if(NOT EXISTS ${prefix}/include/bmsdi/protocol.h)
  message(FATAL_ERROR "find_package_test: bmsdi headers were not installed under ${prefix}/include")
endif()

set(compiler_arg "")
if(SERDP_CXX_COMPILER)
  set(compiler_arg -DCMAKE_CXX_COMPILER=${SERDP_CXX_COMPILER})
endif()
# Only the installed prefix may satisfy find_package: no package registry, no build tree.
run("configure downstream" ${SERDP_CMAKE} -S ${DOWNSTREAM_SOURCE} -B ${build} -G ${SERDP_GENERATOR}
    -DCMAKE_BUILD_TYPE=${SERDP_BUILD_TYPE} ${compiler_arg}
    -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)
file(STRINGS ${build}/CMakeCache.txt serdp_dir_line REGEX "^serdp_DIR:")
string(FIND "${serdp_dir_line}" "${prefix}/" at)
if(NOT at GREATER -1)
  message(FATAL_ERROR "find_package_test: serdp was not found in the installed prefix: ${serdp_dir_line}")
endif()
run("build downstream" ${SERDP_CMAKE} --build ${build})
run("run downstream" ${build}/downstream_autofocus)
string(STRIP "${step_output}" printed)
if(NOT printed STREQUAL "04 04 00 00 00 01 00 00")
  message(FATAL_ERROR "find_package_test: downstream printed '${printed}'")
endif()
message(STATUS "find_package_test: downstream built against ${prefix} and printed ${printed}")
