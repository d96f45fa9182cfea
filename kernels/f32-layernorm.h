// f32 LayerNorm with optional adaLN modulation, one row at a time, for one
// xsimd architecture. Instantiated in the generated units f32-layernorm-<isa>.cpp.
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

// One instance per xsimd path (kernels/isa.inc), each in its own unit.
#define DFP_ISA_PATH(id, name, family, arch, flags, ...) \
  DFP_ISA_SIMD_##family(extern template DFP_F32_LAYERNORM_INSTANCE(arch_##id);)
#include "kernels/isa.inc"
#undef DFP_ISA_PATH

namespace layernorm_detail {

// R rows at once: each row's sums run in the same order as one row alone
// (so the bits do not depend on how rows are grouped), the R independent
// chains interleaved so their add/fma latencies overlap.
template <class A, int R>
DFP_INLINE void rows(int n, const float* x, int ldx, const float* gamma, const float* beta, float eps,
                     const float* shift, const float* scale, int ldm, float* y, int ldy) {
  using V = simd::vf<A>;
  constexpr int W = simd::width<A>;
  const int nfull = n / W * W;
  const int rem = n - nfull;
  const float* xr[R];
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) xr[r] = x + std::size_t(r) * ldx;
  // Pass 1: mean.
  V s[R];
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) s[r] = V(0.0f);
  for (int j = 0; j < nfull; j += W)
#pragma GCC unroll 4
    for (int r = 0; r < R; ++r) s[r] = s[r] + simd::load<A>(xr[r] + j);
  float mu[R];
  V mean[R];
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) {
    if (rem) s[r] = s[r] + simd::load_lanes<A>(xr[r] + nfull, 0, rem, 0.0f);
    mu[r] = simd::hsum<A>(s[r]) / float(n);
    mean[r] = V(mu[r]);
  }
  // Pass 2: biased variance around the mean.
  V q[R];
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) q[r] = V(0.0f);
  for (int j = 0; j < nfull; j += W)
#pragma GCC unroll 4
    for (int r = 0; r < R; ++r) {
      const V d = simd::load<A>(xr[r] + j) - mean[r];
      q[r] = simd::fmadd<A>(d, d, q[r]);
    }
  V rstd[R];
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) {
    if (rem) {  // lanes past n padded with the mean: they add 0
      const V d = simd::load_lanes<A>(xr[r] + nfull, 0, rem, mu[r]) - mean[r];
      q[r] = simd::fmadd<A>(d, d, q[r]);
    }
    const V var(simd::hsum<A>(q[r]) / float(n));
    rstd[r] = V(1.0f) / xsimd::sqrt(var + V(eps));
  }
  // Pass 3: normalise, affine, modulate.
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) {
    const float* sh = shift ? shift + std::size_t(r) * ldm : nullptr;
    const float* sc = scale ? scale + std::size_t(r) * ldm : nullptr;
    float* yr = y + std::size_t(r) * ldy;
    auto norm = [&](int j, int hi) {
      const bool full = hi == W;
      auto ld = [&](const float* p, float pad) {
        return full ? simd::load<A>(p + j) : simd::load_lanes<A>(p + j, 0, hi, pad);
      };
      V v = (ld(xr[r], 0.0f) - mean[r]) * rstd[r];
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

}  // namespace layernorm_detail

template <class A>
void f32_layernorm::operator()(A, int m, int n, const float* x, int ldx, const float* gamma, const float* beta,
                               float eps, const float* shift, const float* scale, int ldm, float* y,
                               int ldy) const {
  if (n <= 0) return;
  int r = 0;
  for (; r + 4 <= m; r += 4)
    layernorm_detail::rows<A, 4>(n, x + std::size_t(r) * ldx, ldx, gamma, beta, eps,
                                 shift ? shift + std::size_t(r) * ldm : nullptr,
                                 scale ? scale + std::size_t(r) * ldm : nullptr, ldm, y + std::size_t(r) * ldy, ldy);
  for (; r < m; ++r)
    layernorm_detail::rows<A, 1>(n, x + std::size_t(r) * ldx, ldx, gamma, beta, eps,
                                 shift ? shift + std::size_t(r) * ldm : nullptr,
                                 scale ? scale + std::size_t(r) * ldm : nullptr, ldm, y + std::size_t(r) * ldy, ldy);
}

}  // namespace dfp::kernels
