# End-to-end tests of the `ptsim` program: they run the real binary and check exit codes and output.
ptsim_add_test(NAME cli_tests SOURCES design_command_test.cpp run_command_test.cpp reliability_test.cpp
               LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(cli_tests PRIVATE PTSIM_EXE="$<TARGET_FILE:ptsim>")
add_dependencies(cli_tests ptsim)
