// y = exp(x) elementwise, f32, for one xsimd architecture. Instantiated in the
// generated units f32-vexp-<isa>.cpp. xsimd's Cephes-style expf: range reduction by
// ln 2, degree-5 polynomial, 0 below -87.3 (no denormal results), extended
// to ln(FLT_MAX) by simd::exp_full.
#pragma once

#include "kernels/simd.h"

namespace dfp::kernels {

struct f32_vexp {
  template <class Arch>
  void operator()(Arch, int n, const float* x, float* y) const;
};

#define DFP_F32_VEXP_INSTANCE(A) void f32_vexp::operator()<A>(A, int n, const float* x, float* y) const

// One instance per xsimd path (kernels/isa.inc), each in its own unit.
#define DFP_ISA_PATH(id, name, family, arch, flags, ...) \
  DFP_ISA_SIMD_##family(extern template DFP_F32_VEXP_INSTANCE(arch_##id);)
#include "kernels/isa.inc"
#undef DFP_ISA_PATH

template <class A>
void f32_vexp::operator()(A, int n, const float* x, float* y) const {
  simd::map<A>(n, x, y, [](const simd::vf<A>& v) { return simd::exp_full<A>(v); });
}

}  // namespace dfp::kernels
