# libstation: the operator's station (HTTP + WebSocket, Boost.Beast) beside a recorder. The
# page's files in web/ are compiled in (embed.cmake), so nothing is read from disk at run time.
set(_web_files index.html station.js station.css)
set(_web_deps "")
foreach(f IN LISTS _web_files)
  list(APPEND _web_deps ${CMAKE_CURRENT_SOURCE_DIR}/web/${f})
endforeach()
string(REPLACE ";" "," _web_list "${_web_files}")
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/web
          -DFILES=${_web_list} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
  DEPENDS ${_web_deps} ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
  COMMENT "Embedding the station's page" VERBATIM)
serdp_add_library(NAME station
  SRCS options.cpp api.cpp station.cpp preview.cpp ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
  PUBLIC_LIBS serdp::core
  PRIVATE_LIBS serdp::recorder serdp::oculus serdp::blackmagic serdp::bmsdi spdlog::spdlog Boost::headers
               Threads::Threads opencv_core opencv_imgproc opencv_imgcodecs
  PACKAGES spdlog Boost Threads OpenCV)
target_include_directories(serdp_station PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
