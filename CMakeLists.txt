cmake_minimum_required(VERSION 3.25)
project(serdp VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Stereo video + imaging sonar recording, calibration and SLAM for underwater manipulation")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Layers must stay acyclic: the build fails if library targets ever form a cycle.
set_property(GLOBAL PROPERTY GLOBAL_DEPENDS_NO_CYCLES ON)

option(SERDP_WERROR "Treat compiler warnings as errors" OFF)
option(SERDP_ASAN "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(SERDP_TSAN "Build with ThreadSanitizer" OFF)
option(SERDP_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(SERDP_BUILD_TOOLS "Build the command-line tools" ON)
option(SERDP_BUILD_BENCH "Build benchmarks" ON)
include(CTest)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(SerdpHelpers)
include(SerdpDependencies)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# Libraries bottom to top; a folder is added once it exists.
set(SERDP_LIBRARIES core eval bmsdi oculus videoencoder blackmagic sim input recorder calib lsdslam lsdslam/stereo station fusion)
foreach(lib IN LISTS SERDP_LIBRARIES)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/${lib}/CMakeLists.txt)
    add_subdirectory(src/${lib})
  endif()
endforeach()

if(SERDP_BUILD_TOOLS)
  file(GLOB _tool_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/tools/*)
  list(SORT _tool_dirs)
  foreach(dir IN LISTS _tool_dirs)
    if(EXISTS ${dir}/CMakeLists.txt)
      add_subdirectory(${dir})
    endif()
  endforeach()
endif()

if(BUILD_TESTING AND PROJECT_IS_TOP_LEVEL)
  add_subdirectory(tests)
endif()

if(SERDP_BUILD_BENCH AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()

include(SerdpInstall)
