# agriloc_can: Husky A300 Lynx CAN wheel odometry (decoder, odometry, SocketCAN
# and candump-replay transports, candump writer for the simulator).
add_library(agriloc_can STATIC
  src/candump_log.cpp
  src/lynx_candump_writer.cpp
  src/lynx_decoder.cpp
  src/wheel_odometry.cpp
  src/socketcan_source.cpp
  src/replay_source.cpp
  src/can_odometry.cpp)
target_include_directories(agriloc_can PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(agriloc_can PUBLIC agriloc_core tl::expected PRIVATE agriloc_warnings)
add_library(agriloc::can ALIAS agriloc_can)
agriloc_install_library(agriloc_can HEADERS include/agriloc/can)
