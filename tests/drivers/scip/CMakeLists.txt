# Tests for drivers/scip (issue 5).
agriloc_add_test(NAME scip_parser_test SOURCES parser_test.cpp LIBS agriloc_scip TIMEOUT 120)

agriloc_add_fuzzer(NAME scip_parser_fuzz SOURCES fuzz_scip_parser.cpp LIBS agriloc_scip
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)

if(AGRILOC_BUILD_BENCHMARKS)
  add_executable(bench_scip bench_scip.cpp)
  target_link_libraries(bench_scip PRIVATE agriloc_scip benchmark::benchmark agriloc_warnings)
endif()
agriloc_add_test(NAME scip_fake_test SOURCES fake_test.cpp LIBS agriloc_scip TIMEOUT 120)
agriloc_add_test(NAME scip_clock_filter_test SOURCES clock_filter_test.cpp LIBS agriloc_scip TIMEOUT 60)
agriloc_add_test(NAME scip_usb_test SOURCES usb_descriptor_test.cpp LIBS agriloc_scip PkgConfig::LIBUSB TIMEOUT 60)
agriloc_add_test(NAME scip_driver_test SOURCES driver_test.cpp LIBS agriloc_scip agriloc_test_alloc TIMEOUT 240)
agriloc_add_test(NAME scip_log_replay_test SOURCES log_replay_test.cpp LIBS agriloc_scip agriloc_io TIMEOUT 120)
agriloc_add_test(NAME scip_deadline_test SOURCES deadline_test.cpp LIBS agriloc_scip TIMEOUT 120)
