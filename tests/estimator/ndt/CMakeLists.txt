# Tests and benchmark of agriloc_ndt.
agriloc_add_test(NAME ndt_map_test SOURCES ndt_map_test.cpp LIBS agriloc_ndt)
agriloc_add_test(NAME ndt_matcher_test SOURCES ndt_matcher_test.cpp
  LIBS agriloc_ndt agriloc_test_alloc)
target_include_directories(ndt_matcher_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(ndt_map_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

if(AGRILOC_BUILD_BENCHMARKS)
  add_executable(bench_ndt bench_ndt.cpp)
  target_include_directories(bench_ndt PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(bench_ndt PRIVATE agriloc_ndt benchmark::benchmark agriloc_warnings)
endif()
