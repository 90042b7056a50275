# agriloc_scip: Hokuyo SCIP 2.0 driver (parser, session, transports, clock
# filter, daemon-facing ScipDriver) and the SCIP device fake.
add_library(agriloc_scip STATIC
  src/parser.cpp
  src/encoder.cpp)
target_include_directories(agriloc_scip PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(agriloc_scip
  PUBLIC agriloc_core tl::expected
  PRIVATE agriloc_warnings PkgConfig::LIBUSB Threads::Threads)
