# core is used for the shared exit codes only (header); bmsdi itself has no dependencies.
serdp_add_tool(NAME bm_camctl SRCS main.cpp LIBS serdp::bmsdi serdp::core)
