ptsim_add_test(NAME simulation_tests SOURCES simulator_test.cpp LIBS ptsim_simulation)
