serdp_add_test(NAME input/folders SRCS folders_test.cpp LIBS serdp::input opencv_imgcodecs)
serdp_add_test(NAME input/mov SRCS mov_test.cpp LIBS serdp::input serdp::videoencoder opencv_imgproc)
