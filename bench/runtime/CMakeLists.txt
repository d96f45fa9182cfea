# Planner latency: encoder, one denoiser call, full plans, with the FMA peak
# probe of bench/kernels compiled into the same binary.
add_executable(bench_plan bench_plan.cpp)
target_link_libraries(bench_plan PRIVATE dfp benchmark::benchmark Threads::Threads)
target_compile_definitions(bench_plan PRIVATE DFP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
dfp_add_fma_peak_probes(bench_plan)  # bench/kernels/CMakeLists.txt
