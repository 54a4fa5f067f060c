# End-to-end tests of the `ptsim` program: they run the real binary and check exit codes and output.
ptsim_add_test(NAME cli_tests SOURCES design_command_test.cpp run_command_test.cpp reliability_test.cpp
               LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(cli_tests PRIVATE PTSIM_EXE="$<TARGET_FILE:ptsim>")
add_dependencies(cli_tests ptsim)

# `ptsim sweep` and `ptsim replay` as processes; they read the sweep files with ptsim_sweep.
# With PTSIM_WITH_MPI, sweep_mpi_test runs `mpirun -np 2` on loopback (skipped otherwise).
ptsim_add_test(NAME sweep_cli_tests SOURCES sweep_command_test.cpp sweep_mpi_test.cpp LIBS ptsim_sweep)
target_compile_definitions(sweep_cli_tests PRIVATE PTSIM_EXE="$<TARGET_FILE:ptsim>")
if(PTSIM_WITH_MPI)
  target_compile_definitions(sweep_cli_tests PRIVATE PTSIM_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()
add_dependencies(sweep_cli_tests ptsim)

# Outputs never destroyed by accident, failed writes that keep what was finished, corrupt sweep
# files that never crash a command, bounded input and CLI parse errors (all as processes).
ptsim_add_test(NAME output_safety_tests SOURCES output_safety_test.cpp corrupt_sweep_file_test.cpp
               LIBS ptsim_hdf5)
target_compile_definitions(output_safety_tests PRIVATE PTSIM_EXE="$<TARGET_FILE:ptsim>")
if(PTSIM_SANITIZE)
  target_compile_definitions(output_safety_tests PRIVATE PTSIM_CORRUPTIONS=40)
endif()
add_dependencies(output_safety_tests ptsim)
