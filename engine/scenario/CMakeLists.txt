# ptsim_scenario: scenario files (YAML) read into scenario::Scenario, every field validated, and
# the closed-loop specification built from a scenario (design computed or completed).
add_library(ptsim_scenario scenario_loader.cpp closed_loop_spec.cpp)
target_link_libraries(ptsim_scenario PUBLIC ptsim_simulation ptsim_control ptsim_plant ptsim_design
                      PRIVATE yaml-cpp)
ptsim_warnings(ptsim_scenario)
