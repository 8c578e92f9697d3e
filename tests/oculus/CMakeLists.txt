serdp_add_test(NAME oculus/messages SRCS messages_test.cpp LIBS serdp::oculus)
serdp_add_test(NAME oculus/loopback SRCS loopback_test.cpp LIBS serdp::oculus Boost::headers Threads::Threads TIMEOUT 120)
