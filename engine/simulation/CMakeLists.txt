# ptsim_simulation: the closed loop on CVODE and ARKODE (the only module that sees SUNDIALS).
add_library(ptsim_simulation closed_loop_spec.cpp simulator.cpp make_simulator.cpp settling_error_estimate.cpp polar_closed_loop.cpp rotating_frame.cpp physical_closed_loop.cpp rest_point.cpp centred_polar_integrator.cpp linear_segment_propagator.cpp run_recorder.cpp homogeneous_coordinates.cpp
            integrator.cpp cvode_integrator.cpp erk_integrator.cpp nominal_closed_form.cpp control_history.cpp predictor.cpp
            delayed_simulator.cpp sampled_simulator.cpp output_grid.cpp tail_turn.cpp)
target_link_libraries(ptsim_simulation PUBLIC ptsim_design ptsim_control ptsim_plant
                      PRIVATE SUNDIALS::cvode SUNDIALS::arkode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense
                      SUNDIALS::sunlinsoldense SUNDIALS::sunnonlinsolfixedpoint)
ptsim_warnings(ptsim_simulation)
