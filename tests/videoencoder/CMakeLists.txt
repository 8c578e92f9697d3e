serdp_add_test(NAME videoencoder/gpmf SRCS gpmf_test.cpp LIBS serdp::videoencoder)
serdp_add_test(NAME videoencoder/roundtrip SRCS roundtrip_test.cpp LIBS serdp::videoencoder opencv_imgproc)
serdp_add_test(NAME videoencoder/interleave SRCS interleave_test.cpp LIBS serdp::videoencoder opencv_imgproc)
serdp_add_test(NAME videoencoder/crash SRCS crash_test.cpp LIBS serdp::videoencoder opencv_imgproc)
