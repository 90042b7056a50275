# agriloc_localizer: the AMCL+NDT loop. No I/O, no threads.
add_library(agriloc_localizer STATIC
  src/localizer.cpp
  src/covariance.cpp
  src/surface_probe.cpp
  src/scan_prep.cpp
  src/hypothesis_search.cpp)
target_include_directories(agriloc_localizer PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(agriloc_localizer PUBLIC agriloc_amcl agriloc_ndt agriloc_global agriloc_core
  PRIVATE agriloc_warnings)
add_library(agriloc::localizer ALIAS agriloc_localizer)
agriloc_install_library(agriloc_localizer HEADERS include/agriloc/localizer)
