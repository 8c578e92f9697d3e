# bmsdi: Blackmagic SDI Camera Control Protocol. Bottom layer: standard library only, plus
# core's header-only core/error.h (the serdp error kinds; no link to serdp::core, whose
# headers are installed in the same include folder).
serdp_add_library(NAME bmsdi
  SRCS protocol.cpp parameters.cpp video_mode.cpp vanc.cpp text.cpp)
