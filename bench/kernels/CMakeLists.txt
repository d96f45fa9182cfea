# Kernel speed per ISA path: the model's GEMM shapes, layernorm, attention,
# and the fp32 FMA peak of each path (1 and 2 threads) to read them against.

# dfp_add_fma_peak_probes(target): the peak probe is ISA code, one unit per
# xsimd path this build compiles (kernels/isa.inc), each with the kernels'
# flags of its path, and fma-peak-probes.cpp to find them by Isa.
function(dfp_add_fma_peak_probes target)
  set(dir "${PROJECT_SOURCE_DIR}/bench/kernels")
  target_sources(${target} PRIVATE "${dir}/fma-peak-probes.cpp")
  get_property(isas GLOBAL PROPERTY DFP_KERNEL_SIMD_ISAS)
  foreach(isa IN LISTS isas)
    get_property(flags GLOBAL PROPERTY DFP_KERNEL_ISA_FLAGS_${isa})
    target_sources(${target} PRIVATE "${dir}/f32-fma-peak-${isa}.cpp")
    if(flags)
      set_source_files_properties("${dir}/f32-fma-peak-${isa}.cpp" TARGET_DIRECTORY ${target}
                                  PROPERTIES COMPILE_OPTIONS "${flags}")
    endif()
  endforeach()
  target_include_directories(${target} SYSTEM PRIVATE $<TARGET_PROPERTY:xsimd,INTERFACE_INCLUDE_DIRECTORIES>)
endfunction()

add_executable(bench_kernels bench_kernels.cpp)
target_link_libraries(bench_kernels PRIVATE dfp_kernels benchmark::benchmark OpenMP::OpenMP_CXX)
dfp_add_fma_peak_probes(bench_kernels)
