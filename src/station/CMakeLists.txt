# libstation: the operator's station (HTTP + WebSocket, Boost.Beast) beside a recorder. The
# page's files in web/ are compiled in (embed.cmake), so nothing is read from disk at run time.
# viewer3d.js is the demo report's 3D view (scripts/report), shared; three.js itself is served
# from Debian's libjs-three at its installed path (station.cpp).
set(_web_files index.html station.js station.css player.html player.js slam.html slam.js colors.js ${PROJECT_SOURCE_DIR}/scripts/report/viewer3d.js)
set(_web_deps "")
foreach(f IN LISTS _web_files)
  if(IS_ABSOLUTE ${f})
    list(APPEND _web_deps ${f})
  else()
    list(APPEND _web_deps ${CMAKE_CURRENT_SOURCE_DIR}/web/${f})
  endif()
endforeach()
string(REPLACE ";" "," _web_list "${_web_files}")
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/web
          -DFILES=${_web_list} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
  DEPENDS ${_web_deps} ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
  COMMENT "Embedding the station's page" VERBATIM)
serdp_add_library(NAME station
  SRCS options.cpp api.cpp station.cpp preview.cpp slam.cpp fuse.cpp player.cpp slam_view.cpp ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
  PUBLIC_LIBS serdp::core
  PRIVATE_LIBS serdp::recorder serdp::fusion serdp::videoencoder serdp::lsdslam_stereo serdp::lsdslam serdp::oculus serdp::blackmagic serdp::bmsdi spdlog::spdlog Boost::headers
               Threads::Threads opencv_core opencv_imgproc opencv_imgcodecs
  PACKAGES spdlog Boost Threads OpenCV)
target_include_directories(serdp_station PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
