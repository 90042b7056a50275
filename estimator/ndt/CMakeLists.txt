# agriloc_ndt: 2D NDT map and scan-to-map registration (issue 4).
add_library(agriloc_ndt STATIC
  src/ndt_map.cpp
  src/ndt_matcher.cpp)
target_include_directories(agriloc_ndt PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(agriloc_ndt PUBLIC agriloc_core Eigen3::Eigen PRIVATE agriloc_warnings)

# bench_ndt: tests/estimator/ndt/bench_ndt.cpp (uses the synthetic worlds of the tests).
