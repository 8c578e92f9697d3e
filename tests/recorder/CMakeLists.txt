# recorder/pipeline: the library in-process. recorder/recorder: end-to-end tests of the
# serdp_recorder tool (the CLI contract: run the built binary, read files back with MovReader).
if(TARGET serdp::recorder)
  serdp_add_test(NAME recorder/pipeline SRCS pipeline_test.cpp
    LIBS serdp::recorder serdp::videoencoder serdp::core opencv_imgcodecs TIMEOUT 300)
endif()
if(TARGET serdp_recorder_tool AND TARGET serdp::videoencoder)
  serdp_add_test(NAME recorder/recorder SRCS recorder_test.cpp LIBS serdp::videoencoder serdp::core TIMEOUT 900)
  add_dependencies(test_recorder_recorder serdp_recorder_tool)
  if(TARGET serdp_player)
    add_dependencies(test_recorder_recorder serdp_player)
  endif()
endif()
