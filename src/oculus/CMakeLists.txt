serdp_add_library(NAME oculus
  SRCS messages.cpp ping.cpp sonar_image.cpp framer.cpp files.cpp sim_source.cpp simulator.cpp client.cpp fan_image.cpp
       fuzz_entry.cpp
  PUBLIC_LIBS serdp::core opencv_core
  PRIVATE_LIBS spdlog::spdlog ZLIB::ZLIB Boost::headers Threads::Threads opencv_imgproc opencv_imgcodecs
  PACKAGES spdlog ZLIB Boost Threads OpenCV)
# The sample loops (image sum, builder) need the vectorizer, which -O2 barely runs on GCC 12.
set_source_files_properties(ping.cpp fan_image.cpp PROPERTIES COMPILE_OPTIONS "-O3")
# Fuzz builds instrument every library (serdp_sanitize with SERDP_FUZZ; targets in tests/fuzz).
