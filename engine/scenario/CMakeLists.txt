# ptsim_yaml_reader: the strict YAML layer (yaml_reader.hpp), fuzzed alone.
add_library(ptsim_yaml_reader yaml_reader.cpp)
target_link_libraries(ptsim_yaml_reader PUBLIC ptsim_math yaml-cpp)
ptsim_warnings(ptsim_yaml_reader)

# ptsim_scenario: scenario files (YAML) read into scenario::Scenario (the sections and the sweep
# block on the reader), every field validated, and the closed-loop specification built from a
# scenario (design computed or completed).
add_library(ptsim_scenario scenario_loader.cpp scenario_sections.cpp sweep_block.cpp
            closed_loop_spec.cpp)
target_link_libraries(ptsim_scenario PUBLIC ptsim_yaml_reader ptsim_simulation ptsim_control
                      ptsim_plant ptsim_design)
ptsim_warnings(ptsim_scenario)
