# agriloc_core: pose math, timestamped message structs, occupancy grid and the
# parameter protocol. Header-mostly; depends on nothing but Eigen.
add_library(agriloc_core STATIC
  src/core.cpp)
target_include_directories(agriloc_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(agriloc_core PUBLIC Eigen3::Eigen PRIVATE agriloc_warnings)
add_library(agriloc::core ALIAS agriloc_core)
agriloc_install_library(agriloc_core HEADERS include/agriloc/core)
