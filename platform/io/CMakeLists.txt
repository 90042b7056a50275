# agriloc_io: map_server maps (YAML + PGM), CARMEN logs, TUM trajectories.
add_library(agriloc_io STATIC
  src/carmen.cpp
  src/carmen_writer.cpp
  src/map_loader.cpp
  src/tum.cpp)
target_include_directories(agriloc_io PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(agriloc_io PUBLIC agriloc_core PRIVATE yaml-cpp agriloc_warnings)
