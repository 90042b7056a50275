# agriloc_sim: the palm-oil plantation simulator (world, route, odometry, laser, writer).
add_library(agriloc_sim STATIC
  src/world.cpp
  src/route.cpp
  src/simulator.cpp
  src/write_run.cpp
  src/field.cpp
  src/map_styles.cpp)
target_include_directories(agriloc_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(agriloc_sim PUBLIC agriloc_core agriloc_can PRIVATE agriloc_io agriloc_warnings)
