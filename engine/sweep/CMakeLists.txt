# ptsim_sweep: Monte Carlo sweeps -- the grid of cells (grid.hpp), initial-state sampling
# (initial_state.hpp), the thread pool (runner.hpp), per-cell statistics (statistics.hpp),
# progress (progress.hpp), and a whole sweep into a sweep file (execute.hpp). The plain spec
# struct (sweep_spec.hpp) is header-only: ptsim_scenario reads it without linking this library.
find_package(Threads REQUIRED)
add_library(ptsim_sweep grid.cpp initial_state.cpp statistics.cpp runner.cpp progress.cpp execute.cpp)
target_link_libraries(ptsim_sweep PUBLIC ptsim_scenario ptsim_simulation ptsim_hdf5 Threads::Threads)
ptsim_warnings(ptsim_sweep)

# MPI (optional, PTSIM_WITH_MPI; top-level CMakeLists.txt): mpi_runner.cpp is always compiled,
# with the MPI implementation only when the switch is on.
target_sources(ptsim_sweep PRIVATE mpi_runner.cpp)
if(PTSIM_WITH_MPI)
  # The C API only (OpenMPI's mpi.h would pull in the deprecated C++ bindings).
  target_compile_definitions(ptsim_sweep PRIVATE PTSIM_WITH_MPI=1 OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
  target_link_libraries(ptsim_sweep PUBLIC MPI::MPI_C)
endif()
