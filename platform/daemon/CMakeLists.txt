# agriloc_daemon: wiring of drivers, estimator, DDS and runtime (used by agrilocd,
# `agriloc replay-daemon` and the tests); agrilocd: the daemon executable.
add_library(agriloc_daemon STATIC
  # The stages in data-path order (docs/daemon.md), then the wiring.
  src/scip_source.cpp
  src/scan_log_source.cpp
  src/can_source.cpp
  src/dds_source.cpp
  src/merge_stage.cpp
  src/estimator_stage.cpp
  src/degradation_ladder.cpp
  src/scan_latency.cpp
  src/publish_stage.cpp
  src/supervision.cpp
  src/pose_recorder.cpp
  src/report.cpp
  src/daemon.cpp
  src/agrilocd_main.cpp
  src/carmen_provider.cpp
  src/replay.cpp)
target_include_directories(agriloc_daemon PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(agriloc_daemon
  PUBLIC agriloc_runtime agriloc_config agriloc_localizer agriloc_scip agriloc_can agriloc_dds agriloc_io agriloc_mapstore
  PRIVATE agriloc_warnings)

add_executable(agrilocd src/main.cpp)
target_link_libraries(agrilocd PRIVATE agriloc_daemon agriloc_warnings)
install(TARGETS agrilocd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
