# Kernel speed per ISA path: the model's GEMM shapes, layernorm, attention,
# and the fp32 FMA peak of each path (1 and 2 threads) to read them against.

# dfp_add_fma_peak_probes(target) is defined in kernels/CMakeLists.txt
# (dfp-bench uses it too, and is built without bench/).

add_executable(bench_kernels bench_kernels.cpp)
target_link_libraries(bench_kernels PRIVATE dfp_kernels benchmark::benchmark OpenMP::OpenMP_CXX)
dfp_add_fma_peak_probes(bench_kernels)
