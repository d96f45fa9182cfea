// In-place, max-subtracted f32 softmax of one row, for one xsimd
// architecture. Instantiated in the generated units f32-softmax-<isa>.cpp.
//
// Three passes in a fixed order: max; e = exp(x - max) stored back and
// summed in vector lanes (padding lanes add exp(-inf) = 0); x = e * (1 / sum).
// The row helpers are shared with f32-attention.h.
#pragma once

#include "kernels/simd.h"

namespace dfp::kernels {

struct f32_softmax {
  template <class Arch>
  void operator()(Arch, int n, float* x) const;
};

#define DFP_F32_SOFTMAX_INSTANCE(A) void f32_softmax::operator()<A>(A, int n, float* x) const

// One instance per xsimd path (kernels/isa.inc), each in its own unit.
#define DFP_ISA_PATH(id, name, family, arch, flags, ...) \
  DFP_ISA_SIMD_##family(extern template DFP_F32_SOFTMAX_INSTANCE(arch_##id);)
#include "kernels/isa.inc"
#undef DFP_ISA_PATH

namespace softmax_detail {

template <class A>
inline float row_max(int n, const float* x) {
  using V = simd::vf<A>;
  constexpr int W = simd::width<A>;
  const float ninf = -__builtin_huge_valf();
  V mx(ninf);
  int i = 0;
  for (; i + W <= n; i += W) mx = xsimd::max(mx, simd::load<A>(x + i));
  if (i < n) mx = xsimd::max(mx, simd::load_lanes<A>(x + i, 0, n - i, ninf));
  return simd::hmax<A>(mx);
}

// x[i] = exp(x[i] - mx); returns the sum of the new x.
template <class A>
inline float exp_sub_sum(int n, float* x, float mx) {
  using V = simd::vf<A>;
  constexpr int W = simd::width<A>;
  const V m(mx);
  V s(0.0f);
  int i = 0;
  for (; i + W <= n; i += W) {
    const V e = xsimd::exp(simd::load<A>(x + i) - m);
    simd::store<A>(x + i, e);
    s = s + e;
  }
  if (i < n) {
    const V e = xsimd::exp(simd::load_lanes<A>(x + i, 0, n - i, -__builtin_huge_valf()) - m);
    simd::store_lanes<A>(x + i, 0, n - i, e);
    s = s + e;
  }
  return simd::hsum<A>(s);
}

template <class A>
inline void scale_row(int n, float* x, float f) {
  const simd::vf<A> s(f);
  simd::map<A>(n, x, x, [&](const simd::vf<A>& v) { return v * s; });
}

}  // namespace softmax_detail

template <class A>
void f32_softmax::operator()(A, int n, float* x) const {
  if (n <= 0) return;
  const float mx = softmax_detail::row_max<A>(n, x);
  const float sum = softmax_detail::exp_sub_sum<A>(n, x, mx);
  softmax_detail::scale_row<A>(n, x, 1.0f / sum);
}

}  // namespace dfp::kernels
