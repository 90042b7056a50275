agriloc_add_test(NAME can_candump_log_test SOURCES candump_log_test.cpp LIBS agriloc_can)
agriloc_add_test(NAME can_lynx_candump_writer_test SOURCES lynx_candump_writer_test.cpp LIBS agriloc_can)
agriloc_add_test(NAME can_lynx_decoder_test SOURCES lynx_decoder_test.cpp LIBS agriloc_can)
agriloc_add_test(NAME can_wheel_odometry_test SOURCES wheel_odometry_test.cpp LIBS agriloc_can)
agriloc_add_test(NAME can_socketcan_source_test SOURCES socketcan_source_test.cpp LIBS agriloc_can)
agriloc_add_test(NAME can_replay_source_test SOURCES replay_source_test.cpp LIBS agriloc_can)
agriloc_add_test(NAME can_hand_assembled_log_test SOURCES hand_assembled_log_test.cpp LIBS agriloc_can)
agriloc_add_test(NAME can_odometry_test SOURCES can_odometry_test.cpp LIBS agriloc_can agriloc_test_alloc)
agriloc_add_fuzzer(NAME can_fuzz_candump_log SOURCES fuzz_candump_log.cpp LIBS agriloc_can
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/candump)
agriloc_add_fuzzer(NAME can_fuzz_lynx_decoder SOURCES fuzz_lynx_decoder.cpp LIBS agriloc_can
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/frames)
agriloc_add_test(NAME can_sim_test SOURCES can_sim_test.cpp LIBS agriloc_can agriloc_sim agriloc_io)
# The CLI on the hand-assembled log (figures derived in hand_assembled_log_test.cpp)
# and on every log line form.
add_test(NAME can_cli_log COMMAND agriloc can --log ${CMAKE_CURRENT_SOURCE_DIR}/data/lynx_hand_assembled.log --quiet)
  set_tests_properties(can_cli_log PROPERTIES
    PASS_REGULAR_EXPRESSION "summary: 417 frames, 100 odometry samples \\(0 degraded\\), 0.650 m travelled")
  add_test(NAME can_cli_malformed COMMAND agriloc can --log ${CMAKE_CURRENT_SOURCE_DIR}/corpus/candump/line_forms.log)
  set_tests_properties(can_cli_malformed PROPERTIES
    PASS_REGULAR_EXPRESSION "line_forms.log:12: malformed timestamp")
  add_test(NAME can_cli_usage COMMAND agriloc can --log x.log --iface vcan0)
  set_tests_properties(can_cli_usage PROPERTIES PASS_REGULAR_EXPRESSION "give exactly one of --iface or --log")
if(AGRILOC_BUILD_BENCHMARKS)
  add_executable(bench_can bench_can.cpp)
  target_link_libraries(bench_can PRIVATE agriloc_can benchmark::benchmark agriloc_warnings)
endif()
