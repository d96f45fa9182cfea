# Planner latency: encoder, one denoiser call, full plans, with the FMA peak
# probe of bench/kernels compiled into the same binary.
add_executable(bench_plan bench_plan.cpp)
target_link_libraries(bench_plan PRIVATE dfp benchmark::benchmark Threads::Threads)
target_compile_definitions(bench_plan PRIVATE DFP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
get_property(avx512_flags GLOBAL PROPERTY DFP_KERNEL_ISA_FLAGS_avx512)
if(avx512_flags)
  foreach(isa sse42 avx2 avx512)
    get_property(flags GLOBAL PROPERTY DFP_KERNEL_ISA_FLAGS_${isa})
    target_sources(bench_plan PRIVATE ${PROJECT_SOURCE_DIR}/bench/kernels/f32-fma-peak-${isa}.cpp)
    set_source_files_properties(${PROJECT_SOURCE_DIR}/bench/kernels/f32-fma-peak-${isa}.cpp
                                TARGET_DIRECTORY bench_plan PROPERTIES COMPILE_OPTIONS "${flags}")
  endforeach()
  target_compile_definitions(bench_plan PRIVATE DFP_KERNELS_X86=1)
  target_include_directories(bench_plan SYSTEM PRIVATE $<TARGET_PROPERTY:xsimd,INTERFACE_INCLUDE_DIRECTORIES>)
endif()
