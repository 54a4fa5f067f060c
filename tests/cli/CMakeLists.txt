# End-to-end tests of the `ptsim` program: they run the real binary and check exit codes and output.
# COST: DesignCommand.UnreachableRateErrorExitsWithOneAndSaysWhy, 7 s (23 s in the sanitizer suite).
ptsim_add_test(NAME cli_tests SOURCES design_command_test.cpp run_command_test.cpp reliability_test.cpp
               LIBS nlohmann_json::nlohmann_json COST 7)
target_compile_definitions(cli_tests PRIVATE PTSIM_EXE="$<TARGET_FILE:ptsim>")
add_dependencies(cli_tests ptsim)

# `ptsim sweep` and `ptsim replay` as processes; they read the sweep files with ptsim_sweep.
ptsim_add_test(NAME sweep_cli_tests SOURCES sweep_command_test.cpp LIBS ptsim_sweep)
target_compile_definitions(sweep_cli_tests PRIVATE PTSIM_EXE="$<TARGET_FILE:ptsim>")
add_dependencies(sweep_cli_tests ptsim)
# `mpirun -np 2 ptsim sweep` on loopback: registered only when ptsim is built with MPI (a build
# without MPI has no such test, rather than a test that skips); with MPI, a missing mpirun is a
# configuration error, not a skip.
if(PTSIM_WITH_MPI)
  if(NOT MPIEXEC_EXECUTABLE)
    message(FATAL_ERROR "PTSIM_WITH_MPI is ON but no mpiexec/mpirun was found (MPIEXEC_EXECUTABLE)")
  endif()
  # COST: SweepMpi.TwoRanksKilledThenResumedEqualOneThreadBitwise, 12 s (41 s in the sanitizer
  # suite, where without a cost it started last and ran alone on one core; 2026-12-25).
  ptsim_add_test(NAME sweep_mpi_tests SOURCES sweep_mpi_test.cpp LIBS ptsim_sweep COST 12)
  target_compile_definitions(sweep_mpi_tests PRIVATE PTSIM_EXE="$<TARGET_FILE:ptsim>"
                             PTSIM_MPIEXEC="${MPIEXEC_EXECUTABLE}")
  add_dependencies(sweep_mpi_tests ptsim)
endif()

# Outputs never destroyed by accident, failed writes that keep what was finished, corrupt sweep
# files that never crash a command, bounded input and CLI parse errors (all as processes).
# COST: CorruptSweepFile.NoCommandCrashesOnAnySeededByteFlip, the longest test (38 s; 29 s in the
# sanitizer suite, which runs 40 of its corruptions).
ptsim_add_test(NAME output_safety_tests SOURCES output_safety_test.cpp corrupt_sweep_file_test.cpp
               LIBS ptsim_hdf5 COST 38)
target_compile_definitions(output_safety_tests PRIVATE PTSIM_EXE="$<TARGET_FILE:ptsim>")
if(PTSIM_SANITIZE)
  target_compile_definitions(output_safety_tests PRIVATE PTSIM_CORRUPTIONS=40 PTSIM_PLOT_EVERY=40)
endif()
add_dependencies(output_safety_tests ptsim)

# Nominal runs of pt, ct and fxt (oscillator, triple integrator) against the values recorded by
# the engine from before the physical-time phase (nominal_golden.json, rewritten by
# tools/nominal_golden.sh): bitwise, and within the method's settling accuracy (the script's
# docstring says what each tier compares). /usr/bin/python3 for h5py; 77 = skipped.
foreach(tier bitwise accuracy)
  add_test(NAME cli_nominal_golden_${tier}
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/nominal_golden_test.py
                   --ptsim $<TARGET_FILE:ptsim> --check ${CMAKE_CURRENT_SOURCE_DIR}/nominal_golden.json
                   --tier ${tier})
  set_tests_properties(cli_nominal_golden_${tier} PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
endforeach()
