# tools/: the simulator, the evaluator and the `agriloc` command-line tool.
agriloc_add_subdirs(sim eval bench agriloc)
