# platform/runtime tests (prefix runtime_).
agriloc_add_test(NAME runtime_spsc_queue_test SOURCES spsc_queue_test.cpp LIBS agriloc_runtime agriloc_test_alloc TIMEOUT 120)
agriloc_add_test(NAME runtime_merger_test SOURCES merger_test.cpp LIBS agriloc_runtime agriloc_test_alloc TIMEOUT 60)
agriloc_add_test(NAME runtime_state_file_test SOURCES state_file_test.cpp LIBS agriloc_runtime TIMEOUT 120)
agriloc_add_test(NAME runtime_supervisor_test SOURCES supervisor_test.cpp LIBS agriloc_runtime TIMEOUT 60)
agriloc_add_test(NAME runtime_log_threads_test SOURCES log_threads_test.cpp LIBS agriloc_runtime agriloc_test_alloc TIMEOUT 60)
agriloc_add_fuzzer(NAME runtime_state_file_fuzz SOURCES state_file_fuzz.cpp LIBS agriloc_runtime
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus_state)
agriloc_add_test(NAME runtime_chunk_helper_test SOURCES chunk_helper_test.cpp LIBS agriloc_runtime agriloc_test_alloc TIMEOUT 120)
agriloc_add_test(NAME runtime_integrity_test SOURCES integrity_test.cpp LIBS agriloc_runtime TIMEOUT 60)
