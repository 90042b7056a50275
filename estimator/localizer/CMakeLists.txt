# agriloc_localizer: the AMCL+NDT loop (issue 4). No I/O, no threads.
if(NOT TARGET agriloc_amcl)
  message(STATUS "agriloc_localizer: agriloc_amcl not available yet, skipped")
  return()
endif()
add_library(agriloc_localizer STATIC
  src/localizer.cpp
  src/surface_probe.cpp
  src/hypothesis_search.cpp)
target_include_directories(agriloc_localizer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(agriloc_localizer PUBLIC agriloc_amcl agriloc_ndt agriloc_global agriloc_core
  PRIVATE agriloc_warnings)
