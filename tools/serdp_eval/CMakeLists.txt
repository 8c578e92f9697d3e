# The library target is already called serdp_eval: serdp_add_tool names this one serdp_eval_tool.
serdp_add_tool(NAME serdp_eval SRCS main.cpp LIBS serdp::eval serdp::core)
