# Tests of engine/control: the feedback laws, their Filippov set and switch surfaces, and the
# closed-form flow of the homogeneous loop.
ptsim_add_test(NAME control_tests SOURCES controller_test.cpp no_allocation_test.cpp
                               homogeneous_flow_test.cpp sampled_feedback_test.cpp
                               LIBS ptsim_control ptsim_design)
