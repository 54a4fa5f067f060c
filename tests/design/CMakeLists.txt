ptsim_add_test(NAME design_tests SOURCES prescribed_time_design_test.cpp certificate_test.cpp
               lyapunov_rounding_test.cpp LIBS ptsim_design)
