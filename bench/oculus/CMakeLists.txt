serdp_add_bench(NAME oculus SRCS main.cpp LIBS serdp::oculus serdp::core TOOL oc_client)
