serdp_add_test(NAME fusion/occupancy SRCS occupancy_test.cpp LIBS serdp::fusion)
