# agriloc_scip: Hokuyo SCIP 2.0 driver (parser, session, transports, clock
# filter, daemon-facing ScipDriver) and the SCIP device fake (FakeHokuyo,
# FakeServer) used by tests, `agriloc fake-hokuyo` and the replay daemon.
add_library(agriloc_scip STATIC
  src/parser.cpp
  src/encoder.cpp
  src/transport.cpp
  src/usb_transport.cpp
  src/session.cpp
  src/clock_filter.cpp
  src/driver.cpp
  src/fake.cpp
  src/fake_server.cpp)
target_include_directories(agriloc_scip PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(agriloc_scip
  PUBLIC agriloc_core tl::expected Threads::Threads
  PRIVATE agriloc_warnings PkgConfig::LIBUSB)
add_library(agriloc::scip ALIAS agriloc_scip)
agriloc_install_library(agriloc_scip HEADERS include/agriloc/scip)
