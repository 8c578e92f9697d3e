serdp_add_test(NAME oculus/messages SRCS messages_test.cpp LIBS serdp::oculus)
