# Tests of engine/sweep (and of the sweep file, engine/io/sweep_file.hpp): the grid, initial-state
# sampling, statistics against a direct computation, the runner (serial == threads, bitwise), the
# PMIx socket option of the MPI runner (without MPI).
ptsim_add_test(NAME sweep_tests
               SOURCES grid_test.cpp initial_state_test.cpp statistics_test.cpp runner_test.cpp
                       mpi_runner_test.cpp
               LIBS ptsim_sweep)
