# Tests and benchmark of agriloc_localizer.
agriloc_add_test(NAME localizer_test SOURCES localizer_test.cpp
  LIBS agriloc_localizer agriloc_test_alloc)
target_include_directories(localizer_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/estimator/ndt)

if(AGRILOC_BUILD_BENCHMARKS)
  add_executable(bench_localizer bench_localizer.cpp)
  target_include_directories(bench_localizer PRIVATE ${PROJECT_SOURCE_DIR}/tests/estimator/ndt)
  target_link_libraries(bench_localizer PRIVATE agriloc_localizer benchmark::benchmark agriloc_warnings)
endif()

agriloc_add_test(NAME localizer_search_test SOURCES search_test.cpp
  LIBS agriloc_localizer agriloc_test_alloc)
target_include_directories(localizer_search_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/estimator/ndt)

agriloc_add_test(NAME localizer_tracker_test SOURCES tracker_test.cpp LIBS agriloc_localizer)
agriloc_add_test(NAME localizer_surface_probe_test SOURCES surface_probe_test.cpp LIBS agriloc_localizer)
agriloc_add_test(NAME localizer_scan_prep_test SOURCES scan_prep_test.cpp
  LIBS agriloc_localizer agriloc_test_alloc)
