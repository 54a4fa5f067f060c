# ptsim_cli: the `ptsim` command-line program; one file per subcommand.
add_library(ptsim_cli_commands design_command.cpp plot_command.cpp run_command.cpp sweep_command.cpp
            replay_command.cpp run_metadata.cpp export_command.cpp output_guard.cpp fatal_signal.cpp)
target_link_libraries(ptsim_cli_commands PUBLIC ptsim_io ptsim_hdf5 ptsim_scenario ptsim_simulation
                      ptsim_sweep CLI11::CLI11)
target_compile_definitions(ptsim_cli_commands PRIVATE PTSIM_VERSION="${PROJECT_VERSION}"
                           PTSIM_TOOLS_DIR="${PROJECT_SOURCE_DIR}/tools"
                           PTSIM_PYTHON_DIR="${PROJECT_SOURCE_DIR}/engine/python")
target_include_directories(ptsim_cli_commands PRIVATE ${PTSIM_GENERATED_DIR})
add_dependencies(ptsim_cli_commands ptsim_git_revision)
ptsim_warnings(ptsim_cli_commands)

add_executable(ptsim main.cpp)
target_link_libraries(ptsim PRIVATE ptsim_cli_commands)
target_compile_definitions(ptsim PRIVATE PTSIM_VERSION="${PROJECT_VERSION}")
target_include_directories(ptsim PRIVATE ${PTSIM_GENERATED_DIR})
add_dependencies(ptsim ptsim_git_revision)
ptsim_warnings(ptsim)
set_target_properties(ptsim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
