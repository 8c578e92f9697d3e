# sim sits above blackmagic: the simulated head is also a blackmagic::CaptureSource (capture_source.cpp).
serdp_add_library(NAME sim
  SRCS scene.cpp scene_primitives.cpp scene_objects.cpp scene_ply.cpp scene_io.cpp motion.cpp camera_renderer.cpp sonar_renderer.cpp sensor_head.cpp dataset.cpp
       capture_source.cpp
  PUBLIC_LIBS serdp::core serdp::oculus serdp::blackmagic opencv_core
  PRIVATE_LIBS spdlog::spdlog TBB::tbb opencv_imgproc opencv_imgcodecs Threads::Threads
  PACKAGES OpenCV TBB spdlog Threads)
