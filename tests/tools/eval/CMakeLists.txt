agriloc_add_test(NAME eval_metrics_test SOURCES metrics_test.cpp LIBS agriloc_eval agriloc_io)
