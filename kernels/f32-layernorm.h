// f32 LayerNorm with optional adaLN modulation, one row at a time, for one
// xsimd architecture. Instantiated in kernels/f32-layernorm-<isa>.cpp.
//
// Two passes over the row in a fixed order: mean = sum(x) / n, then
// var = sum((x - mean)^2) / n (biased), each summed in vector lanes from
// the left with the partial last vector padded (0 for the sum, the mean for
// the variance, so pads add exactly 0), the lanes then reduced in
// xsimd::hadd's fixed order. Then y = (x - mean) * rstd * gamma + beta,
// y = y * (1 + scale) + shift.
// Element i is read before y[i] is written, so x and y may alias.
#pragma once

#include "kernels/simd.h"

namespace dfp::kernels {

struct f32_layernorm {
  template <class Arch>
  void operator()(Arch, int m, int n, const float* x, int ldx, const float* gamma, const float* beta, float eps,
                  const float* shift, const float* scale, int ldm, float* y, int ldy) const;
};

#define DFP_F32_LAYERNORM_INSTANCE(A)                                                                          \
  void f32_layernorm::operator()<A>(A, int m, int n, const float* x, int ldx, const float* gamma,             \
                                    const float* beta, float eps, const float* shift, const float* scale,     \
                                    int ldm, float* y, int ldy) const

#if DFP_KERNELS_X86
extern template DFP_F32_LAYERNORM_INSTANCE(arch_sse42);
extern template DFP_F32_LAYERNORM_INSTANCE(arch_avx2);
extern template DFP_F32_LAYERNORM_INSTANCE(arch_avx512);
#endif

template <class A>
void f32_layernorm::operator()(A, int m, int n, const float* x, int ldx, const float* gamma, const float* beta,
                               float eps, const float* shift, const float* scale, int ldm, float* y,
                               int ldy) const {
  using V = simd::vf<A>;
  constexpr int W = simd::width<A>;
  if (n <= 0) return;
  const int nfull = n / W * W;
  const int rem = n - nfull;
  for (int r = 0; r < m; ++r) {
    const float* xr = x + std::size_t(r) * ldx;
    float* yr = y + std::size_t(r) * ldy;
    // Pass 1: mean.
    V s(0.0f);
    for (int j = 0; j < nfull; j += W) s = s + simd::load<A>(xr + j);
    if (rem) s = s + simd::load_lanes<A>(xr + nfull, 0, rem, 0.0f);
    const float mu = simd::hsum<A>(s) / float(n);
    const V mean(mu);
    // Pass 2: biased variance around the mean.
    V q(0.0f);
    for (int j = 0; j < nfull; j += W) {
      const V d = simd::load<A>(xr + j) - mean;
      q = simd::fmadd<A>(d, d, q);
    }
    if (rem) {
      const V d = simd::load_lanes<A>(xr + nfull, 0, rem, mu) - mean;
      q = simd::fmadd<A>(d, d, q);
    }
    const V var(simd::hsum<A>(q) / float(n));
    const V rstd = V(1.0f) / xsimd::sqrt(var + V(eps));
    // Pass 3: normalise, affine, modulate.
    const float* sh = shift ? shift + std::size_t(r) * ldm : nullptr;
    const float* sc = scale ? scale + std::size_t(r) * ldm : nullptr;
    auto norm = [&](int j, int hi) {
      const bool full = hi == W;
      auto ld = [&](const float* p, float pad) {
        return full ? simd::load<A>(p + j) : simd::load_lanes<A>(p + j, 0, hi, pad);
      };
      V v = (ld(xr, 0.0f) - mean) * rstd;
      if (gamma) v = v * ld(gamma, 1.0f);
      if (beta) v = v + ld(beta, 0.0f);
      if (sc) v = v * (V(1.0f) + ld(sc, 0.0f));
      if (sh) v = v + ld(sh, 0.0f);
      if (full) {
        simd::store<A>(yr + j, v);
      } else {
        simd::store_lanes<A>(yr + j, 0, hi, v);
      }
    };
    for (int j = 0; j < nfull; j += W) norm(j, W);
    if (rem) norm(nfull, rem);
  }
}

}  // namespace dfp::kernels
