# bmsdi: Blackmagic SDI Camera Control Protocol. Bottom layer: standard library only.
serdp_add_library(NAME bmsdi
  SRCS protocol.cpp parameters.cpp video_mode.cpp vanc.cpp text.cpp)
