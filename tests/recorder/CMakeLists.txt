# End-to-end tests of serdp_recorder (run the built tool; read files back with MovReader).
if(TARGET serdp_recorder AND TARGET serdp::videoencoder)
  serdp_add_test(NAME recorder/recorder SRCS recorder_test.cpp LIBS serdp::videoencoder serdp::core TIMEOUT 900)
  add_dependencies(test_recorder_recorder serdp_recorder)
  if(TARGET serdp_player)
    add_dependencies(test_recorder_recorder serdp_player)
  endif()
endif()
