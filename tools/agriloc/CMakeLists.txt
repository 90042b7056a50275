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
  cmd_config.cpp
  cmd_bag.cpp)
target_link_libraries(agriloc PRIVATE agriloc_cli agriloc_warnings Threads::Threads)
# Every module library that exists is linked; modules register themselves by
# defining their target in their own CMakeLists.txt.
foreach(lib agriloc_core agriloc_amcl agriloc_ndt agriloc_localizer agriloc_config agriloc_io agriloc_bag
            agriloc_sim agriloc_eval agriloc_bench agriloc_scip agriloc_can agriloc_runtime agriloc_dds)
  if(TARGET ${lib})
    target_link_libraries(agriloc PRIVATE ${lib})
  endif()
endforeach()
# issue 7 (additive): replay-daemon runs the daemon wiring in-process.
if(TARGET agriloc_daemon)
  target_link_libraries(agriloc PRIVATE agriloc_daemon)
  target_compile_definitions(agriloc PRIVATE AGRILOC_HAVE_DAEMON)
endif()
install(TARGETS agriloc RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
