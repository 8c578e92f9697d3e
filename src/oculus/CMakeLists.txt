serdp_add_library(NAME oculus
  SRCS messages.cpp ping.cpp framer.cpp files.cpp sim_source.cpp simulator.cpp client.cpp
  PUBLIC_LIBS serdp::core
  PRIVATE_LIBS spdlog::spdlog ZLIB::ZLIB Boost::headers Threads::Threads
  PACKAGES spdlog ZLIB Boost Threads)
