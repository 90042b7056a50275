agriloc_add_test(NAME eval_metrics_test SOURCES metrics_test.cpp LIBS agriloc_eval agriloc_io)
agriloc_add_fuzzer(NAME eval_fuzz SOURCES fuzz_eval.cpp LIBS agriloc_eval agriloc_io
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
