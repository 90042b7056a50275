# Tests of agriloc_amcl.
agriloc_add_test(NAME amcl_unit_test
  SOURCES rng_test.cpp kld_test.cpp likelihood_field_test.cpp motion_model_test.cpp se2_property_test.cpp
    nav2_models_test.cpp
  LIBS agriloc_amcl)
agriloc_add_test(NAME amcl_filter_test
  SOURCES filter_test.cpp nav2_filter_test.cpp
  LIBS agriloc_amcl agriloc_test_alloc)
agriloc_add_test(NAME amcl_parallel_test
  SOURCES parallel_test.cpp
  LIBS agriloc_amcl agriloc_runtime agriloc_test_alloc)

if(AGRILOC_BUILD_BENCHMARKS)
  add_executable(bench_amcl bench_amcl.cpp)
  target_link_libraries(bench_amcl PRIVATE agriloc_amcl agriloc_runtime benchmark::benchmark agriloc_warnings)
endif()
