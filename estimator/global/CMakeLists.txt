# agriloc_global: global search (branch-and-bound correlative scan matching)
# for global localisation, kidnap recovery and wide initial poses.
# No I/O, no threads.
add_library(agriloc_global STATIC
  src/global_matcher.cpp)
target_include_directories(agriloc_global PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(agriloc_global PUBLIC agriloc_core PRIVATE agriloc_amcl agriloc_warnings)
target_compile_options(agriloc_global PRIVATE $<$<CONFIG:Release>:-O3>)
add_library(agriloc::global ALIAS agriloc_global)
agriloc_install_library(agriloc_global HEADERS include/agriloc/global)
