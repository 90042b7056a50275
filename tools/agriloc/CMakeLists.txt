# The `agriloc` command-line tool: links the same libraries as the daemon.
add_library(agriloc_cli STATIC cli.cpp)
target_include_directories(agriloc_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(agriloc_cli PRIVATE agriloc_warnings)

add_executable(agriloc
  main.cpp
  cmd_sim.cpp
  cmd_replay.cpp
  cmd_eval.cpp
  cmd_fake_hokuyo.cpp
  cmd_scan.cpp
  cmd_can.cpp
  cmd_replay_daemon.cpp
  cmd_echo.cpp
  cmd_bench_robustness.cpp
  cmd_bench_accuracy.cpp
  cmd_bench_coverage.cpp
  cmd_config.cpp
  cmd_bag.cpp
  cmd_map.cpp)
# The same libraries as the daemon (replay-daemon runs the daemon wiring in-process).
# Every one is required: a missing module is a configure error, not a smaller tool.
target_link_libraries(agriloc PRIVATE agriloc_cli agriloc_warnings Threads::Threads
  agriloc::estimator agriloc::drivers agriloc::config agriloc::io agriloc::bag agriloc::runtime agriloc::dds
  agriloc::daemon agriloc::mapstore agriloc_sim agriloc_eval agriloc_bench)
install(TARGETS agriloc RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
