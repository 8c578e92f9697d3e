# libblackmagic: capture sources, stereo pairing, camera-control output.
# The DeckLink backend is compiled only when the DeckLink SDK headers are present.
set(SERDP_DECKLINK_SDK_DIR "${PROJECT_SOURCE_DIR}/third_party/decklink/include"
    CACHE PATH "Folder holding DeckLinkAPI.h (Blackmagic Desktop Video SDK, Linux/include)")

set(_bm_srcs stereo_pairer.cpp file_sources.cpp camera_control.cpp camera_keys.cpp v210.cpp decklink_common.cpp)
set(_bm_have_decklink OFF)
if(EXISTS "${SERDP_DECKLINK_SDK_DIR}/DeckLinkAPI.h")
  set(_bm_have_decklink ON)
  list(APPEND _bm_srcs decklink_sdk.cpp)
  # The SDK ships the dispatch code that dlopens libDeckLinkAPI.so at run time.
  if(EXISTS "${SERDP_DECKLINK_SDK_DIR}/DeckLinkAPIDispatch.cpp")
    list(APPEND _bm_srcs "${SERDP_DECKLINK_SDK_DIR}/DeckLinkAPIDispatch.cpp")
  endif()
endif()
message(STATUS "blackmagic: DeckLink backend ${_bm_have_decklink} (SDK dir: ${SERDP_DECKLINK_SDK_DIR})")

# The simulated sensor head's capture source lives in sim (above this library).
serdp_add_library(NAME blackmagic
  SRCS ${_bm_srcs}
  PUBLIC_LIBS serdp::core opencv_core
  PRIVATE_LIBS serdp::bmsdi spdlog::spdlog opencv_imgproc opencv_imgcodecs opencv_videoio Threads::Threads
  PACKAGES OpenCV spdlog Threads)

if(_bm_have_decklink)
  target_compile_definitions(serdp_blackmagic PRIVATE SERDP_HAVE_DECKLINK=1)
  # SDK headers are not warning-clean; keep them out of -Werror.
  target_include_directories(serdp_blackmagic SYSTEM PRIVATE "${SERDP_DECKLINK_SDK_DIR}")
  target_link_libraries(serdp_blackmagic PRIVATE ${CMAKE_DL_LIBS})
  if(EXISTS "${SERDP_DECKLINK_SDK_DIR}/DeckLinkAPIDispatch.cpp")
    set_source_files_properties("${SERDP_DECKLINK_SDK_DIR}/DeckLinkAPIDispatch.cpp" PROPERTIES COMPILE_OPTIONS "-w")
  endif()
endif()
