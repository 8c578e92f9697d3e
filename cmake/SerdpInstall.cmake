include(CMakePackageConfigHelpers)

# Generate the per-component dependency table for serdpConfig.cmake.
get_property(_comps GLOBAL PROPERTY SERDP_COMPONENTS)
set(SERDP_COMPONENT_TABLE "")
foreach(c IN LISTS _comps)
  get_property(_pk GLOBAL PROPERTY SERDP_PACKAGES_${c})
  get_property(_cd GLOBAL PROPERTY SERDP_COMPONENT_DEPS_${c})
  string(APPEND SERDP_COMPONENT_TABLE "set(_serdp_packages_${c} \"${_pk}\")\nset(_serdp_deps_${c} \"${_cd}\")\n")
endforeach()
set(SERDP_ALL_COMPONENTS "${_comps}")

install(EXPORT serdpTargets NAMESPACE serdp:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/serdp)
export(EXPORT serdpTargets NAMESPACE serdp:: FILE ${PROJECT_BINARY_DIR}/serdpTargets.cmake)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/serdpConfig.cmake.in
  ${PROJECT_BINARY_DIR}/serdpConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/serdp)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/serdpConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/serdpConfig.cmake ${PROJECT_BINARY_DIR}/serdpConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/serdp)
