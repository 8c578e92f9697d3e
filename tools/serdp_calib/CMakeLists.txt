# The library target is already called serdp_calib (serdp_add_library NAME calib), so the
# tool target gets another name and only its output file is serdp_calib.
add_executable(serdp_calib_tool main.cpp)
target_link_libraries(serdp_calib_tool PRIVATE serdp::calib serdp::core opencv_imgcodecs opencv_imgproc spdlog::spdlog
                                               CLI11::CLI11)
target_include_directories(serdp_calib_tool PRIVATE ${PROJECT_SOURCE_DIR}/tools)
serdp_warnings(serdp_calib_tool)
serdp_sanitize(serdp_calib_tool)
set_target_properties(serdp_calib_tool PROPERTIES OUTPUT_NAME serdp_calib RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
install(TARGETS serdp_calib_tool RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
