ptsim_add_test(NAME math_tests SOURCES linalg_test.cpp dilation_test.cpp homogeneous_norm_test.cpp zero_order_hold_test.cpp LIBS ptsim_math)
