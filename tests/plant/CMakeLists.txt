# Tests of engine/plant: signals q1, q2 and the LTI plant (eq. system_q).
ptsim_add_test(NAME plant_tests SOURCES signal_test.cpp lti_plant_test.cpp no_allocation_test.cpp
                             LIBS ptsim_plant)
