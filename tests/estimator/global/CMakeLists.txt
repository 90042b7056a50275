# Tests of agriloc_global.
agriloc_add_test(NAME global_matcher_test SOURCES global_matcher_test.cpp
  LIBS agriloc_global agriloc_test_alloc)
target_include_directories(global_matcher_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/estimator/ndt)

if(AGRILOC_BUILD_BENCHMARKS)
  add_executable(bench_global bench_global.cpp)
  target_include_directories(bench_global PRIVATE ${PROJECT_SOURCE_DIR}/tests/estimator/ndt)
  target_link_libraries(bench_global PRIVATE agriloc_global benchmark::benchmark agriloc_warnings)
endif()
