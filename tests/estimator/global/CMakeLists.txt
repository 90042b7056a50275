# Tests of agriloc_global (issue 9).
if(NOT TARGET agriloc_global)
  return()
endif()
agriloc_add_test(NAME global_matcher_test SOURCES global_matcher_test.cpp
  LIBS agriloc_global agriloc_test_alloc)
target_include_directories(global_matcher_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/estimator/ndt)
