# Google Benchmark programs. Run: build/bench/ptsim_bench (add --benchmark_format=json for tools).
add_executable(ptsim_bench bench_math.cpp bench_design.cpp bench_simulation.cpp bench_noise.cpp
               bench_sweep.cpp)
target_link_libraries(ptsim_bench PRIVATE ptsim_simulation ptsim_sweep benchmark::benchmark
                      benchmark::benchmark_main)
ptsim_warnings(ptsim_bench)
# bench_sweep.cpp: the shipped smoke study, and `ptsim sweep` / `mpirun ptsim sweep` as processes.
target_compile_definitions(ptsim_bench PRIVATE PTSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           PTSIM_EXE="$<TARGET_FILE:ptsim>")
if(PTSIM_WITH_MPI)
  target_compile_definitions(ptsim_bench PRIVATE PTSIM_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()
add_dependencies(ptsim_bench ptsim)
