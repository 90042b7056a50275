cmake_minimum_required(VERSION 3.25)
project(agriloc VERSION 0.1.0 LANGUAGES C CXX
  DESCRIPTION "AMCL+NDT localization daemon for agricultural robots")

# ---------------------------------------------------------------------------
# Build defaults
# ---------------------------------------------------------------------------
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(AGRILOC_WERROR "Treat warnings as errors (on in CI)" OFF)
option(AGRILOC_BUILD_TESTS "Build unit tests" ON)
option(AGRILOC_BUILD_BENCHMARKS "Build Google Benchmark targets" ON)
option(AGRILOC_FUZZ "Build libFuzzer targets, every library instrumented (needs clang)" OFF)
option(AGRILOC_NATIVE "Tune for the build machine (-march=native)" OFF)

include(cmake/AgrilocWarnings.cmake)
include(cmake/AgrilocSanitize.cmake)
include(cmake/AgrilocHelpers.cmake)

# ---------------------------------------------------------------------------
# Dependencies: Debian 12 packages only (tools/install-deps.sh installs them)
# ---------------------------------------------------------------------------
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(tl-expected REQUIRED)
find_package(CycloneDDS REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
if(AGRILOC_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
endif()
if(AGRILOC_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

include(GNUInstallDirs)
include(cmake/AgrilocInstall.cmake)

# ---------------------------------------------------------------------------
# Modules (each folder owns its CMakeLists.txt and lists its sources; every
# one is required: a missing dependency is a configure error)
# ---------------------------------------------------------------------------
add_subdirectory(estimator)
add_subdirectory(drivers)
add_subdirectory(platform)
add_subdirectory(tools)
agriloc_install_package()
if(AGRILOC_BUILD_TESTS)
  add_subdirectory(tests)
endif()

# ---------------------------------------------------------------------------
# Install layout and Debian package
# ---------------------------------------------------------------------------
install(FILES config/agriloc.yaml DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/agriloc)
# Cyclone DDS profiles: the unit points CYCLONEDDS_URI at /etc/agriloc/cyclonedds.xml, which is
# the loopback-only profile until the robot's network is chosen (copy cyclonedds-robot.xml over it).
install(FILES config/cyclonedds-lo.xml DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/agriloc RENAME cyclonedds.xml)
install(FILES config/cyclonedds-lo.xml config/cyclonedds-robot.xml DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/agriloc)
include(cmake/AgrilocPackaging.cmake OPTIONAL)
