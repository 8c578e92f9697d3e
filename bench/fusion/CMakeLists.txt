# The acoustic update's speed and memory (docs/fusion.md).
serdp_add_bench(NAME fusion SRCS main.cpp LIBS serdp::fusion serdp::oculus serdp::core TOOL serdp_fuse)
