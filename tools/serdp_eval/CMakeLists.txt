# The library target is already called serdp_eval (serdp_<lib>), so the tool target gets a
# different name and only its file is serdp_eval.
serdp_add_tool(NAME serdp_eval_tool SRCS main.cpp LIBS serdp::eval serdp::core)
set_target_properties(serdp_eval_tool PROPERTIES OUTPUT_NAME serdp_eval)
