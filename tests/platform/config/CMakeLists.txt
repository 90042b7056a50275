# Tests of agriloc_config: loader errors, defaults round trip, the shipped file; fuzzer.
agriloc_add_test(NAME config_test SOURCES config_test.cpp nav2_config_test.cpp LIBS agriloc_config TIMEOUT 60)
agriloc_add_fuzzer(NAME config_fuzz SOURCES fuzz_config.cpp LIBS agriloc_config
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
