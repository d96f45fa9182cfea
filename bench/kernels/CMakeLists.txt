# Kernel speed per ISA path: the model's GEMM shapes, layernorm, attention,
# and the fp32 FMA peak of each path (1 and 2 threads) to read them against.
add_executable(bench_kernels bench_kernels.cpp)
target_link_libraries(bench_kernels PRIVATE dfp_kernels benchmark::benchmark OpenMP::OpenMP_CXX)

# The peak probe is ISA code: one unit per path, with the kernels' flags.
get_property(avx512_flags GLOBAL PROPERTY DFP_KERNEL_ISA_FLAGS_avx512)
if(avx512_flags)
  foreach(isa sse42 avx2 avx512)
    get_property(flags GLOBAL PROPERTY DFP_KERNEL_ISA_FLAGS_${isa})
    target_sources(bench_kernels PRIVATE f32-fma-peak-${isa}.cpp)
    set_source_files_properties(f32-fma-peak-${isa}.cpp PROPERTIES COMPILE_OPTIONS "${flags}")
  endforeach()
  target_compile_definitions(bench_kernels PRIVATE DFP_KERNELS_X86=1)
  target_include_directories(bench_kernels SYSTEM PRIVATE $<TARGET_PROPERTY:xsimd,INTERFACE_INCLUDE_DIRECTORIES>)
else()
  target_compile_definitions(bench_kernels PRIVATE DFP_KERNELS_X86=0)
endif()
