// In-place f32 activation (GELU erf/tanh, SiLU) for one xsimd architecture.
// Instantiated in kernels/f32-vact-<isa>.cpp. The same simd::activate the
// GEMM epilogue applies, so a fused and an unfused activation agree.
#pragma once

#include "kernels/simd.h"

namespace dfp::kernels {

struct f32_vact {
  template <class Arch>
  void operator()(Arch, Act act, int n, float* x) const;
};

#define DFP_F32_VACT_INSTANCE(A) void f32_vact::operator()<A>(A, Act act, int n, float* x) const

#if DFP_KERNELS_X86
extern template DFP_F32_VACT_INSTANCE(arch_sse42);
extern template DFP_F32_VACT_INSTANCE(arch_avx2);
extern template DFP_F32_VACT_INSTANCE(arch_avx512);
#endif

template <class A>
void f32_vact::operator()(A, Act act, int n, float* x) const {
  using V = simd::vf<A>;
  switch (act) {
    case Act::none: return;
    case Act::gelu_erf: simd::map<A>(n, x, x, [](const V& v) { return simd::gelu_erf<A>(v); }); return;
    case Act::gelu_tanh: simd::map<A>(n, x, x, [](const V& v) { return simd::gelu_tanh<A>(v); }); return;
    case Act::silu: simd::map<A>(n, x, x, [](const V& v) { return simd::silu<A>(v); }); return;
  }
}

}  // namespace dfp::kernels
