# Tests of engine/scenario: the shipped scenarios load, defaults apply, and every malformed file of
# tests/data/bad/ gives a ScenarioError with the file, the position, the key path and the expectation.
ptsim_add_test(NAME scenario_tests SOURCES scenario_loader_test.cpp scenario_bad_files_test.cpp
               spec_rules_test.cpp closed_loop_spec_test.cpp
               LIBS ptsim_scenario)
