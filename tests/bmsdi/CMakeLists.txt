serdp_add_test(NAME bmsdi/protocol SRCS protocol_test.cpp LIBS serdp::bmsdi)
serdp_add_test(NAME bmsdi/parameters SRCS parameters_test.cpp LIBS serdp::bmsdi)
serdp_add_test(NAME bmsdi/vanc SRCS vanc_test.cpp LIBS serdp::bmsdi)
serdp_add_test(NAME bmsdi/text SRCS text_test.cpp LIBS serdp::bmsdi)
serdp_add_test(NAME bmsdi/camctl SRCS camctl_test.cpp LIBS serdp::bmsdi)
if(TARGET bm_camctl)
  add_dependencies(test_bmsdi_camctl bm_camctl)
endif()

# Their libFuzzer targets (fuzz_bmsdi): tests/fuzz, scripts/fuzz.
