# agriloc_ndt: 2D NDT map and scan-to-map registration.
add_library(agriloc_ndt STATIC
  src/ndt_map.cpp
  src/ndt_matcher.cpp)
target_include_directories(agriloc_ndt PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(agriloc_ndt PUBLIC agriloc_core Eigen3::Eigen PRIVATE agriloc_warnings)

# bench_ndt: tests/estimator/ndt/bench_ndt.cpp (uses the synthetic worlds of the tests).
add_library(agriloc::ndt ALIAS agriloc_ndt)
agriloc_install_library(agriloc_ndt HEADERS include/agriloc/ndt)
