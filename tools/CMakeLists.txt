# tools/: the simulator, the evaluator and the `agriloc` command-line tool.
add_subdirectory(sim)
add_subdirectory(eval)
add_subdirectory(bench)
add_subdirectory(agriloc)
