serdp_add_test(NAME oculus/messages SRCS messages_test.cpp LIBS serdp::oculus)
serdp_add_test(NAME oculus/loopback SRCS loopback_test.cpp LIBS serdp::oculus Boost::headers Threads::Threads TIMEOUT 120)
serdp_add_test(NAME oculus/files SRCS files_test.cpp LIBS serdp::oculus opencv_imgcodecs TIMEOUT 120)
serdp_add_test(NAME oculus/tools SRCS tools_test.cpp LIBS serdp::oculus Boost::headers Threads::Threads TIMEOUT 120)
if(SERDP_BUILD_TOOLS)
  add_dependencies(test_oculus_tools oc_client oculus_sim)
endif()

# Their libFuzzer targets (fuzz_oculus): tests/fuzz, scripts/fuzz.
