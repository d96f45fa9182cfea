# SIMD kernels and their scalar references.
#
# One translation unit per (kernel, ISA), each compiled with its own -m flags
# (xsimd's documented dispatch: a functor template in kernels/<op>.h, explicit
# instantiation in kernels/<op>-<isa>.cpp, extern template everywhere else).
# dispatch.cpp is baseline code: it checks the CPU and fills the table.
# No -march=native: the same library runs on any CPU of its architecture.

set(DFP_KERNEL_OPS f32-gemm f32-layernorm f32-vact f32-vexp f32-softmax f32-attention)

add_library(dfp_kernels STATIC dispatch.cpp pack-linear.cpp reference.cpp)
foreach(op IN LISTS DFP_KERNEL_OPS)
  target_sources(dfp_kernels PRIVATE ${op}-scalar.cpp)
endforeach()

if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64|x86|i[3-6]86)$")
  set(DFP_KERNEL_ISA_FLAGS_sse42 -msse4.2)
  set(DFP_KERNEL_ISA_FLAGS_avx2 -mavx2 -mfma)
  set(DFP_KERNEL_ISA_FLAGS_avx512 -mavx512f -mavx512bw -mavx512dq -mavx512vl -mfma)
  # GCC 12 warns about its own _mm512_undefined_ps() (self-initialised, GCC bug
  # 105593, fixed in 13) wherever xsimd inlines an AVX-512 intrinsic using it.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    list(APPEND DFP_KERNEL_ISA_FLAGS_avx512 -Wno-maybe-uninitialized)
  endif()
  foreach(isa sse42 avx2 avx512)
    # One list of flags, also for other per-ISA units (bench/kernels' FMA probe).
    set_property(GLOBAL PROPERTY DFP_KERNEL_ISA_FLAGS_${isa} "${DFP_KERNEL_ISA_FLAGS_${isa}}")
    foreach(op IN LISTS DFP_KERNEL_OPS)
      target_sources(dfp_kernels PRIVATE ${op}-${isa}.cpp)
      set_source_files_properties(${op}-${isa}.cpp PROPERTIES COMPILE_OPTIONS "${DFP_KERNEL_ISA_FLAGS_${isa}}")
    endforeach()
  endforeach()
  target_compile_definitions(dfp_kernels PRIVATE DFP_KERNELS_X86=1)
else()
  target_compile_definitions(dfp_kernels PRIVATE DFP_KERNELS_X86=0)
endif()

target_include_directories(dfp_kernels PUBLIC ${PROJECT_SOURCE_DIR})
# No silent a*b+c -> fma contraction: every fused multiply-add is written out
# (simd::fmadd), so a value's bits depend only on the code that computes it,
# never on how the compiler treated the body or the tail of a loop.
target_compile_options(dfp_kernels PRIVATE -ffp-contract=off)
# xsimd is header-only and only the kernel units include it (kernels.h does
# not), so it is a private dependency. Its headers are taken rather than the
# imported target: Debian's xsimd 8.1 lists "xtl" in the target's link
# interface without depending on xtl (needed only for XSIMD_ENABLE_XTL_COMPLEX),
# which would put a missing -lxtl on every link line.
if(TARGET xtl)
  target_link_libraries(dfp_kernels PRIVATE xsimd)
else()
  target_include_directories(dfp_kernels SYSTEM PRIVATE $<TARGET_PROPERTY:xsimd,INTERFACE_INCLUDE_DIRECTORIES>)
endif()
