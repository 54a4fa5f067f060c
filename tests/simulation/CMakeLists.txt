ptsim_add_test(NAME simulation_tests SOURCES simulator_test.cpp disturbed_reference_test.cpp tail_turn_test.cpp
               vector_operations_test.cpp
               LIBS ptsim_simulation)
ptsim_add_test(NAME simulation_unmatched_tests SOURCES unmatched_disturbance_test.cpp
               LIBS ptsim_simulation)
ptsim_add_test(NAME simulation_allocation_tests SOURCES no_allocation_test.cpp LIBS ptsim_simulation)
ptsim_add_test(NAME simulation_delay_tests SOURCES control_history_test.cpp predictor_test.cpp
               delayed_simulator_test.cpp LIBS ptsim_simulation)
ptsim_add_test(NAME simulation_sampled_tests SOURCES sampled_simulator_test.cpp
               certified_designs_sampled_delayed_test.cpp LIBS ptsim_simulation)
ptsim_add_test(NAME simulation_physical_phase_tests SOURCES physical_phase_test.cpp linear_segment_test.cpp
               LIBS ptsim_simulation)
# Noisy runs against the independent reference of noise_reference.hpp: the paper's oscillator and
# the plant library (scenarios/plant_*.yaml, hence ptsim_scenario).
ptsim_add_test(NAME simulation_noise_fidelity_tests SOURCES noise_reference.cpp noise_fidelity_test.cpp
               noise_fidelity_plants_test.cpp extremes_regression_test.cpp sliding_point_test.cpp
               LIBS ptsim_simulation ptsim_scenario)
ptsim_add_test(NAME simulation_rest_point_tests SOURCES rest_point_test.cpp centred_polar_integrator_test.cpp
               LIBS ptsim_simulation ptsim_scenario)
ptsim_add_test(NAME simulation_output_grid_tests SOURCES output_grid_test.cpp LIBS ptsim_simulation ptsim_scenario)
ptsim_add_test(NAME simulation_coordinates_tests SOURCES homogeneous_coordinates_test.cpp LIBS ptsim_simulation)
ptsim_add_test(NAME simulation_error_estimate_tests SOURCES settling_error_estimate_test.cpp LIBS ptsim_simulation)
ptsim_add_test(NAME simulation_input_range_tests SOURCES input_range_test.cpp LIBS ptsim_simulation)
ptsim_add_test(NAME simulation_rotating_frame_tests SOURCES rotating_frame_test.cpp LIBS ptsim_simulation)
ptsim_add_test(NAME simulation_audit_tests SOURCES audit_regression_test.cpp disturbed_law_scale_test.cpp
               LIBS ptsim_simulation)
ptsim_add_test(NAME simulation_erk_tests SOURCES erk_integrator_test.cpp LIBS ptsim_simulation)
# tv at its default freeze under a sinusoidal disturbance against a long-double Radau IIA
# reference in physical time (plant library scenarios, hence ptsim_scenario).
ptsim_add_test(NAME simulation_tv_sinusoid_tests SOURCES tv_sinusoid_reference_test.cpp
               LIBS ptsim_simulation ptsim_scenario)
# RunSimulator::set_stop in every phase family against the uninterrupted run (a prefix, bitwise).
ptsim_add_test(NAME simulation_stop_request_tests SOURCES stop_request_test.cpp
               LIBS ptsim_simulation ptsim_scenario)
