// In-place f32 activation (GELU erf/tanh, SiLU) for one xsimd architecture.
// Instantiated in the unit f32-vact-<isa>.cpp generated for each xsimd path
// (kernels/kernel-unit.cpp.in). The same activations (simd::with_activation)
// the GEMM epilogue applies, so a fused and an unfused activation agree.
#pragma once

#include "kernels/simd.h"

namespace dfp::kernels {

struct f32_vact {
  template <class Arch>
  void operator()(Arch, Act act, int n, float* x) const;
};

#define DFP_F32_VACT_INSTANCE(A) void f32_vact::operator()<A>(A, Act act, int n, float* x) const

// One instance per xsimd path (kernels/isa.inc), each in its own unit.
#define DFP_ISA_PATH(id, name, family, arch, flags, ...) \
  DFP_ISA_SIMD_##family(extern template DFP_F32_VACT_INSTANCE(arch_##id);)
#include "kernels/isa.inc"
#undef DFP_ISA_PATH

template <class A>
void f32_vact::operator()(A, Act act, int n, float* x) const {
  if (act == Act::none) return;
  simd::with_activation<A>(act, [&](auto f) { simd::map<A>(n, x, x, f); });
}

}  // namespace dfp::kernels
