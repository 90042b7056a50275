# End-to-end tests of `agriloc replay`: sim -> replay -> eval.
agriloc_add_test(NAME replay_e2e_test SOURCES replay_e2e_test.cpp LIBS agriloc_io TIMEOUT 240)
target_compile_definitions(replay_e2e_test PRIVATE
  AGRILOC_BIN="$<TARGET_FILE:agriloc>"
  AGRILOC_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/replay_e2e")
add_dependencies(replay_e2e_test agriloc)
# agriloc replay of the MIT CSAIL log with a Nav2 params file.
agriloc_add_test(NAME nav2_replay_test SOURCES nav2_replay_test.cpp TIMEOUT 240)
target_compile_definitions(nav2_replay_test PRIVATE
  AGRILOC_BIN="$<TARGET_FILE:agriloc>"
  AGRILOC_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/nav2_replay")
add_dependencies(nav2_replay_test agriloc)

# End-to-end tests of `agriloc map` (compiled maps) and replay from an .agrimap.
agriloc_add_test(NAME map_e2e_test SOURCES map_e2e_test.cpp TIMEOUT 240)
target_compile_definitions(map_e2e_test PRIVATE
  AGRILOC_BIN="$<TARGET_FILE:agriloc>"
  AGRILOC_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/map_e2e")
add_dependencies(map_e2e_test agriloc)
