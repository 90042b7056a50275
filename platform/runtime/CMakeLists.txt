# agriloc_runtime: threads, clocks, SPSC queues, heartbeats, supervisor (sd_notify),
# logging, pose state file, time-ordered merger. No estimator or driver code.
add_library(agriloc_runtime STATIC
  src/primitives.cpp
  src/log.cpp
  src/supervisor.cpp
  src/state_file.cpp
  src/merger.cpp
  src/stamp_guard.cpp
  src/integrity.cpp
  src/chunk_helper.cpp)
target_include_directories(agriloc_runtime PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(agriloc_runtime
  PUBLIC agriloc_core tl::expected Threads::Threads
  PRIVATE PkgConfig::SYSTEMD agriloc_warnings)
