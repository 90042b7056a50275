# platform/daemon tests (prefix daemon_).
agriloc_add_test(NAME daemon_replay_test SOURCES daemon_replay_test.cpp
    LIBS agriloc_daemon agriloc_sim agriloc_test_alloc TIMEOUT 300)
  target_compile_definitions(daemon_replay_test PRIVATE AGRILOCD_PATH="$<TARGET_FILE:agrilocd>")
add_dependencies(daemon_replay_test agrilocd)
agriloc_add_test(NAME daemon_integrity_test SOURCES daemon_integrity_test.cpp
  LIBS agriloc_daemon agriloc_sim TIMEOUT 300)

# DDS sources end to end (a Cyclone peer; with Fast DDS installed also a Fast DDS peer).
agriloc_add_test(NAME daemon_dds_input_test SOURCES daemon_dds_input_test.cpp
  LIBS agriloc_daemon agriloc_bag agriloc_test_alloc TIMEOUT 600 LABELS dds)
target_include_directories(daemon_dds_input_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/platform/dds)
agriloc_add_test(NAME daemon_dds_faults_test SOURCES daemon_dds_faults_test.cpp
  LIBS agriloc_daemon TIMEOUT 300 LABELS dds)
target_include_directories(daemon_dds_faults_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/platform/dds)
find_package(fastrtps QUIET)
find_package(fastcdr QUIET)
if(fastrtps_FOUND AND fastcdr_FOUND)
  target_link_libraries(daemon_dds_input_test PRIVATE fastrtps fastcdr)
  target_compile_definitions(daemon_dds_input_test PRIVATE AGRILOC_HAVE_FASTDDS=1)
endif()
agriloc_add_test(NAME daemon_served_scan_test SOURCES served_scan_test.cpp LIBS agriloc_daemon TIMEOUT 60)
  agriloc_add_test(NAME daemon_ladder_test SOURCES degradation_ladder_test.cpp LIBS agriloc_daemon TIMEOUT 60)
target_include_directories(daemon_ladder_test PRIVATE ${PROJECT_SOURCE_DIR}/platform/daemon/src)
agriloc_add_test(NAME daemon_stages_test SOURCES stages_test.cpp LIBS agriloc_daemon TIMEOUT 60)
target_include_directories(daemon_stages_test PRIVATE ${PROJECT_SOURCE_DIR}/platform/daemon/src)

# systemd-analyze verify on the unit, with ExecStart pointing at the built agrilocd.
file(READ ${PROJECT_SOURCE_DIR}/systemd/agrilocd.service _unit)
  string(REPLACE "/usr/bin/agrilocd" "$<TARGET_FILE:agrilocd>" _unit "${_unit}")
  file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/unit/agrilocd.service CONTENT "${_unit}")
  add_test(NAME daemon_systemd_verify
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/systemd_verify.sh ${CMAKE_CURRENT_BINARY_DIR}/unit/agrilocd.service
            ${PROJECT_SOURCE_DIR}/systemd)
set_tests_properties(daemon_systemd_verify PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60)

# Benchmark (not a ctest test): latency and memory through the daemon.
if(AGRILOC_BUILD_BENCHMARKS)
  add_executable(bench_daemon bench_daemon.cpp)
  target_link_libraries(bench_daemon PRIVATE agriloc_daemon agriloc_sim agriloc_dds_loopback benchmark::benchmark agriloc_warnings)
endif()
