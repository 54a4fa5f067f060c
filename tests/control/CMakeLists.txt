# Tests of engine/control: the feedback laws, their Filippov set and switch surfaces.
ptsim_add_test(NAME control_tests SOURCES controller_test.cpp no_allocation_test.cpp
                               LIBS ptsim_control)
