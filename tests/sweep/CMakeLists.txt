# Tests of engine/sweep (and of the sweep file, engine/io/sweep_file.hpp): the grid, initial-state
# sampling, statistics against a direct computation, the runner (serial == threads, bitwise), the
# PMIx socket option of the MPI runner (without MPI).
ptsim_add_test(NAME sweep_tests
               SOURCES grid_test.cpp initial_state_test.cpp statistics_test.cpp runner_test.cpp
                       mpi_runner_test.cpp
               LIBS ptsim_sweep)
# A run depends on its own data only, on plants other than the oscillator and in every phase
# (the audit of 2026-12-24): a run after others is bitwise the run alone, rows for 1 / 2 / 3 threads.
ptsim_add_test(NAME sweep_run_independence_tests SOURCES run_independence_test.cpp LIBS ptsim_sweep COST 60)
