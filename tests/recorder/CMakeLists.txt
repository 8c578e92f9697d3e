# recorder/pipeline: the library in-process. recorder/recorder: end-to-end tests of the
# serdp_recorder tool (the CLI contract: run the built binary, read files back with MovReader).
if(TARGET serdp::recorder)
  serdp_add_test(NAME recorder/pipeline SRCS pipeline_test.cpp
    LIBS serdp::recorder serdp::videoencoder serdp::core opencv_imgcodecs TIMEOUT 300)
endif()
if(TARGET serdp_recorder_tool AND TARGET serdp::videoencoder)
  # Measured 47 s on the loaded 2-core CI box (ci preset); ThreadSanitizer renders 10-20x slower.
  set(_rec_timeout 240)
  if(SERDP_TSAN)
    set(_rec_timeout 900)
  endif()
  serdp_add_test(NAME recorder/recorder SRCS recorder_test.cpp LIBS serdp::videoencoder serdp::core TIMEOUT ${_rec_timeout})
  add_dependencies(test_recorder_recorder serdp_recorder_tool)
  if(TARGET serdp_player)
    add_dependencies(test_recorder_recorder serdp_player)
  endif()
endif()
