serdp_add_test(NAME blackmagic/pairing SRCS pairing_test.cpp LIBS serdp::blackmagic TIMEOUT 60)
serdp_add_test(NAME blackmagic/sources SRCS sources_test.cpp LIBS serdp::blackmagic opencv_imgcodecs opencv_videoio TIMEOUT 120)
serdp_add_test(NAME blackmagic/v210 SRCS v210_test.cpp LIBS serdp::blackmagic TIMEOUT 60)
serdp_add_test(NAME blackmagic/camera_keys SRCS camera_keys_test.cpp LIBS serdp::blackmagic TIMEOUT 60)
