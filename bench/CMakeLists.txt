# Google Benchmark programs. Run: build/bench/ptsim_bench (add --benchmark_format=json for tools).
add_executable(ptsim_bench bench_math.cpp bench_design.cpp bench_simulation.cpp bench_sweep.cpp)
target_link_libraries(ptsim_bench PRIVATE ptsim_simulation ptsim_sweep benchmark::benchmark
                      benchmark::benchmark_main)
ptsim_warnings(ptsim_bench)
