serdp_add_library(NAME sim
  SRCS scene.cpp scene_primitives.cpp scene_objects.cpp scene_ply.cpp scene_io.cpp motion.cpp camera_renderer.cpp sonar_renderer.cpp sensor_head.cpp dataset.cpp
  PUBLIC_LIBS serdp::core serdp::oculus opencv_core
  PRIVATE_LIBS spdlog::spdlog TBB::tbb opencv_imgproc opencv_imgcodecs Threads::Threads
  PACKAGES OpenCV TBB spdlog Threads)
