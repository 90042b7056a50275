agriloc_add_test(NAME sim_world_test SOURCES world_test.cpp LIBS agriloc_sim)
agriloc_add_test(NAME sim_simulator_test SOURCES simulator_test.cpp LIBS agriloc_sim agriloc_io agriloc_can)
