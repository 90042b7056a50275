# agriloc_eval: APE/RPE as evo defines them, Table III reports, SVG plots.
add_library(agriloc_eval STATIC
  src/metrics.cpp
  src/report.cpp
  src/plot.cpp)
target_include_directories(agriloc_eval PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(agriloc_eval PUBLIC agriloc_core agriloc_io Eigen3::Eigen PRIVATE agriloc_warnings)
