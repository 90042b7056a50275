# platform/dds tests. Every test uses its own DDS domain id (17..) and a namespace with the
# process id, and Cyclone is pinned to loopback by CTest (CYCLONEDDS_URI).
agriloc_add_test(NAME dds_publisher_test SOURCES dds_publisher_test.cpp
  LIBS agriloc_dds TIMEOUT 120 LABELS dds)
agriloc_add_test(NAME dds_wire_test SOURCES dds_wire_test.cpp LIBS agriloc_dds LABELS dds)
agriloc_add_test(NAME dds_diagnostics_test SOURCES dds_diagnostics_test.cpp
  LIBS agriloc_dds agriloc_test_alloc LABELS dds)
# platform/dds/msg/LocalizationDiagnostics.msg must declare the IDL's fields in order.
target_compile_definitions(dds_diagnostics_test PRIVATE
  AGRILOC_DIAG_IDL="${PROJECT_SOURCE_DIR}/platform/dds/idl/agriloc_msgs.idl"
  AGRILOC_DIAG_MSG="${PROJECT_SOURCE_DIR}/platform/dds/msg/LocalizationDiagnostics.msg")
agriloc_add_test(NAME dds_initial_pose_test SOURCES dds_initial_pose_test.cpp LIBS agriloc_dds LABELS dds)
# It interposes malloc itself, which the sanitizers' own allocator forbids:
# plain builds only.
if(AGRILOC_SANITIZE STREQUAL "" AND NOT AGRILOC_FUZZ)
  agriloc_add_test(NAME dds_alloc_test SOURCES dds_alloc_test.cpp
    LIBS agriloc_dds agriloc_test_alloc TIMEOUT 60 LABELS dds)
  agriloc_add_test(NAME dds_input_alloc_test SOURCES dds_input_alloc_test.cpp
    LIBS agriloc_dds agriloc_test_alloc TIMEOUT 120 LABELS dds)
endif()
add_executable(dds_test_peer dds_test_peer.cpp)
target_link_libraries(dds_test_peer PRIVATE agriloc_dds agriloc_warnings)
agriloc_add_test(NAME dds_process_test SOURCES dds_process_test.cpp LIBS agriloc_dds TIMEOUT 60 LABELS dds)
target_compile_definitions(dds_process_test PRIVATE DDS_TEST_PEER="$<TARGET_FILE:dds_test_peer>")
add_dependencies(dds_process_test dds_test_peer)
agriloc_add_test(NAME dds_echo_test SOURCES dds_echo_test.cpp LIBS agriloc_dds TIMEOUT 60 LABELS dds)

# The `agriloc echo` command line.
add_test(NAME dds_echo_cli_demo_test
    COMMAND agriloc echo amcl_pose --demo --count 3 --timeout 8 --domain 20 --namespace agriloc_cli_echo)
  set_tests_properties(dds_echo_cli_demo_test PROPERTIES TIMEOUT 30 LABELS dds
    ENVIRONMENT "CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/config/cyclonedds-lo.xml"
    PASS_REGULAR_EXPRESSION "amcl_pose t=[0-9]+\\.[0-9]+ frame=map x=[-0-9.]+ y=[-0-9.]+ yaw=")
  add_test(NAME dds_echo_cli_usage_test COMMAND agriloc echo no_such_topic)
  set_tests_properties(dds_echo_cli_usage_test PROPERTIES TIMEOUT 30 LABELS dds
    PASS_REGULAR_EXPRESSION "unknown topic 'no_such_topic'")
agriloc_add_test(NAME dds_config_test SOURCES dds_config_test.cpp LIBS agriloc_dds TIMEOUT 30 LABELS dds)

if(AGRILOC_BUILD_BENCHMARKS)
  add_executable(bench_dds bench_dds.cpp)
  target_link_libraries(bench_dds PRIVATE agriloc_dds agriloc_dds_loopback benchmark::benchmark agriloc_warnings)
endif()
agriloc_add_fuzzer(NAME dds_input_fuzz SOURCES dds_input_fuzz.cpp LIBS agriloc_dds)
agriloc_add_test(NAME dds_inputs_test SOURCES dds_inputs_test.cpp LIBS agriloc_dds TIMEOUT 120 LABELS dds)
agriloc_add_test(NAME dds_node_test SOURCES dds_node_test.cpp LIBS agriloc_dds TIMEOUT 120 LABELS dds)

# Interop against a second DDS implementation: eProsima Fast DDS 2.9 (Debian libfastrtps-dev,
# installed by tools/install-deps.sh). Skipped, with a note, when it is not installed.
find_package(fastrtps QUIET)
find_package(fastcdr QUIET)
if(fastrtps_FOUND AND fastcdr_FOUND)
  agriloc_add_test(NAME dds_fastdds_interop_test SOURCES dds_fastdds_interop_test.cpp
    LIBS agriloc_dds fastrtps fastcdr TIMEOUT 180 LABELS dds)
  if(AGRILOC_SANITIZE STREQUAL "address")
    # libfastrtps 2.9 (Debian, uninstrumented) frees objects with a sized delete of the wrong size.
    set_tests_properties(dds_fastdds_interop_test PROPERTIES
      ENVIRONMENT_MODIFICATION "ASAN_OPTIONS=string_append::new_delete_type_mismatch=0")
  endif()
else()
  message(STATUS "Fast DDS (libfastrtps-dev) not found: dds_fastdds_interop_test not built")
endif()
agriloc_add_test(NAME dds_log_limiter_test SOURCES dds_log_limiter_test.cpp LIBS agriloc_dds LABELS dds)
