# The library target is already called serdp_calib: serdp_add_tool names this one serdp_calib_tool.
serdp_add_tool(NAME serdp_calib SRCS main.cpp
  LIBS serdp::calib serdp::core opencv_imgcodecs opencv_imgproc spdlog::spdlog)
