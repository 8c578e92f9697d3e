serdp_add_test(NAME fusion/occupancy SRCS occupancy_test.cpp LIBS serdp::fusion)
serdp_add_test(NAME fusion/oculus_adapter SRCS oculus_adapter_test.cpp LIBS serdp::fusion)
