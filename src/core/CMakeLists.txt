serdp_add_library(NAME core
  SRCS time.cpp logging.cpp json.cpp yaml.cpp ply.cpp image_writer.cpp camera.cpp calibration_io.cpp euroc.cpp sonar_geometry.cpp
       trajectory.cpp progress.cpp output.cpp thread_priority.cpp
  PUBLIC_LIBS Eigen3::Eigen
  PRIVATE_LIBS spdlog::spdlog opencv_core opencv_imgcodecs Threads::Threads
  PACKAGES Eigen3 spdlog OpenCV Threads)
