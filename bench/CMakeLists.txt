# Google Benchmark programs. Run: build/bench/ptsim_bench --benchmark_format=json (see README).
add_executable(ptsim_bench bench_math.cpp bench_design.cpp)
target_link_libraries(ptsim_bench PRIVATE ptsim_design benchmark::benchmark benchmark::benchmark_main)
ptsim_warnings(ptsim_bench)
