# The installed CMake package: find_package(agriloc CONFIG) gives agriloc::core,
# agriloc::amcl, agriloc::global, agriloc::ndt, agriloc::localizer, agriloc::estimator
# (all of them), agriloc::scip, agriloc::can and agriloc::drivers (both), the same
# names the tree uses through its ALIAS targets. Headers, archives and the package
# files are the "dev" install component, installed only when asked for (not by a
# plain `cmake --install` nor in the Debian package, which ships the daemon):
#   cmake --install build --prefix /opt/agriloc --component dev
include(CMakePackageConfigHelpers)

set(AGRILOC_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/agriloc)

# agriloc_install_library(<target> [HEADERS <dir>...]): export <target> as
# agriloc::<name without the agriloc_ prefix> and install its archive and the
# header folders given (relative to the calling CMakeLists.txt).
function(agriloc_install_library target)
  cmake_parse_arguments(A "" "" "HEADERS" ${ARGN})
  string(REGEX REPLACE "^agriloc_" "" _name ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${_name})
  install(TARGETS ${target} EXPORT agrilocTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev EXCLUDE_FROM_ALL
    INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  foreach(_h IN LISTS A_HEADERS)
    install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${_h} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/agriloc
      COMPONENT dev EXCLUDE_FROM_ALL)
  endforeach()
endfunction()

# After every module: the export set, agrilocConfig.cmake and its version file.
function(agriloc_install_package)
  # The warning set is linked privately by every archive; exported so the
  # link interface resolves (it carries compile options only, none reach a consumer).
  set_target_properties(agriloc_warnings PROPERTIES EXPORT_NAME warnings)
  install(TARGETS agriloc_warnings EXPORT agrilocTargets COMPONENT dev EXCLUDE_FROM_ALL)
  install(EXPORT agrilocTargets NAMESPACE agriloc:: DESTINATION ${AGRILOC_INSTALL_CMAKEDIR} COMPONENT dev
    EXCLUDE_FROM_ALL)
  configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/agrilocConfig.cmake.in
    ${PROJECT_BINARY_DIR}/agrilocConfig.cmake INSTALL_DESTINATION ${AGRILOC_INSTALL_CMAKEDIR})
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/agrilocConfigVersion.cmake
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/agrilocConfig.cmake ${PROJECT_BINARY_DIR}/agrilocConfigVersion.cmake
    DESTINATION ${AGRILOC_INSTALL_CMAKEDIR} COMPONENT dev EXCLUDE_FROM_ALL)
endfunction()
