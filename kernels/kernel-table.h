// Internal to kernels/: the per-ISA entry points and the table dispatch.cpp
// fills with them. Plain declarations, no xsimd: dispatch.cpp is baseline code.
#pragma once

#include <cstdint>

#include "kernels/isa.h"
#include "kernels/kernels.h"
#include "kernels/kernels.inc"

namespace dfp::kernels {

// Every path of kernels/isa.inc this target compiles provides the kernels of
// kernels/kernels.inc, named <op>__<isa> and defined in <unit>-<isa>.cpp (kernels/CMakeLists.txt).
#define DFP_KERNEL_DECLARE(isa, op, name, unit, params, args) void op##__##isa params;
#define DFP_DECLARE_KERNELS(isa) DFP_KERNELS(DFP_KERNEL_DECLARE, isa)

#define DFP_ISA_PATH(id, name, family, arch, flags, ...) DFP_ISA_BUILT_##family(DFP_DECLARE_KERNELS(id))
#include "kernels/isa.inc"
#undef DFP_ISA_PATH

struct KernelTable {
#define DFP_KERNEL_MEMBER(a, op, name, unit, params, args) decltype(&op##__scalar) name;
  DFP_KERNELS(DFP_KERNEL_MEMBER, _)
#undef DFP_KERNEL_MEMBER
};

#define DFP_KERNEL_ENTRY(isa, op, name, unit, params, args) op##__##isa,
#define DFP_KERNEL_TABLE(isa) \
  KernelTable { DFP_KERNELS(DFP_KERNEL_ENTRY, isa) }

}  // namespace dfp::kernels

#if DFP_ISA_X86
namespace dfp::kernels {
// The avx512 path's GEMM epilogue (kernels/f32-gemm-avx512.cpp), which the
// bf16 kernel shares: the sums of `rows` x `nvec` vectors in t[rows][nvec*16]
// to columns [nc, nc + nvec*16) of y (lanes [lo, hi) when nvec == 1).
void f32_gemm_epilogue__avx512(int rows, int nvec, int lo, int hi, const float* t, int nc, const float* bias,
                               const Epilogue& e, float* y, int ldy, const float* gate);
}  // namespace dfp::kernels
#endif

#if DFP_ISA_AARCH64
namespace dfp::kernels {
// The neon path's GEMM epilogue (kernels/f32-gemm-neon.cpp), which the bfdot
// and fmlal kernels share: the sums of `rows` x `nvec` vectors in
// t[rows][nvec*4] to columns [nc, nc + nvec*4) of y (lanes [lo, hi) when
// nvec == 1).
void f32_gemm_epilogue__neon(int rows, int nvec, int lo, int hi, const float* t, int nc, const float* bias,
                             const Epilogue& e, float* y, int ldy, const float* gate);
}  // namespace dfp::kernels
#endif
