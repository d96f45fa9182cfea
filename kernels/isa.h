// Internal to kernels/ (and the benchmarks' per-path probes): which entries of
// kernels/isa.inc this target compiles. DFP_ISA_BUILT_<family>(...) expands to
// its arguments when the paths of that family are compiled for this target,
// DFP_ISA_SIMD_<family>(...) the same for the xsimd paths only (not the
// portable one). With them an expansion of the list names only functions that
// exist:
//
//   #define DFP_ISA_PATH(id, name, family, arch, flags, ...) DFP_ISA_SIMD_##family(use(arch_##id);)
//   #include "kernels/isa.inc"
//   #undef DFP_ISA_PATH
//
// The family is the compiler's target (DFP_ISA_X86, DFP_ISA_AARCH64), as
// kernels/CMakeLists.txt's is CMAKE_SYSTEM_PROCESSOR; were they to disagree,
// the link would fail on the missing f32_<op>__<id>.
#pragma once

#if defined(__x86_64__) || defined(__i386__)
#define DFP_ISA_X86 1
#else
#define DFP_ISA_X86 0
#endif
#if defined(__aarch64__)
#define DFP_ISA_AARCH64 1
#else
#define DFP_ISA_AARCH64 0
#endif

#define DFP_ISA_KEEP_(...) __VA_ARGS__
#define DFP_ISA_DROP_(...)

#define DFP_ISA_BUILT_portable DFP_ISA_KEEP_
#define DFP_ISA_SIMD_portable DFP_ISA_DROP_
#if DFP_ISA_X86
#define DFP_ISA_BUILT_x86 DFP_ISA_KEEP_
#else
#define DFP_ISA_BUILT_x86 DFP_ISA_DROP_
#endif
#define DFP_ISA_SIMD_x86 DFP_ISA_BUILT_x86
#if DFP_ISA_AARCH64
#define DFP_ISA_BUILT_aarch64 DFP_ISA_KEEP_
#else
#define DFP_ISA_BUILT_aarch64 DFP_ISA_DROP_
#endif
#define DFP_ISA_SIMD_aarch64 DFP_ISA_BUILT_aarch64

// DFP_ISA_GEN_<generated>(...): its arguments for the paths dfp-codegen writes
// kernel sets for (isa.inc's last column), nothing for the others.
#define DFP_ISA_GEN_gen DFP_ISA_KEEP_
#define DFP_ISA_GEN_none DFP_ISA_DROP_
