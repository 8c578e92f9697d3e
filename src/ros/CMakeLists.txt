# ROS interop formats: MCAP writer + reader, ROS 1 bag reader, CDR, the ROS 2 messages serdp exchanges
# (docs/ros.md). zstd / lz4 / bz2 chunk compression through Debian's libraries, kept private.
serdp_add_library(NAME ros
  SRCS cdr.cpp mcap.cpp messages.cpp convert.cpp bag.cpp
  PUBLIC_LIBS serdp::core serdp::oculus Eigen3::Eigen
  PRIVATE_LIBS PkgConfig::COMPRESS ZLIB::ZLIB BZip2::BZip2 spdlog::spdlog
  PACKAGES COMPRESS ZLIB BZip2 spdlog)
