# agriloc_global: global search (branch-and-bound correlative scan matching)
# for global localisation, kidnap recovery and wide initial poses (issue 9).
# No I/O, no threads.
add_library(agriloc_global STATIC
  src/global_matcher.cpp)
target_include_directories(agriloc_global PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(agriloc_global PUBLIC agriloc_core PRIVATE agriloc_amcl agriloc_warnings)
target_compile_options(agriloc_global PRIVATE $<$<CONFIG:Release>:-O3>)
