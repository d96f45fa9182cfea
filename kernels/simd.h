// Internal to kernels/: vector building blocks shared by the per-ISA kernel
// templates (kernels/f32-*.h). Included only by translation units built with
// an ISA's -m flags.
//
// Everything here is a template on the xsimd architecture A, so each ISA unit
// instantiates its own copy under its own symbol and no code compiled for one
// ISA can be picked by the linker for another. For the same reason the kernel
// templates call no non-template inline function from the standard library
// (std::min, std::sqrt, containers ...): its one out-of-line copy could come
// from an AVX-512 unit and crash a baseline caller.
#pragma once

#include <xsimd/xsimd.hpp>

#if defined(__AVX2__) || defined(__AVX512F__)
#include <immintrin.h>
#endif

#include <cstdint>
#include <type_traits>

#include "kernels/isa.h"
#include "kernels/kernels.h"

#if defined(__GNUC__)
#define DFP_INLINE inline __attribute__((always_inline))
#else
#define DFP_INLINE inline
#endif

namespace dfp::kernels {

// The xsimd architecture behind each ISA path this target compiles:
// arch_<id> of every entry of kernels/isa.inc but the portable one.
#define DFP_ISA_PATH(id, name, family, arch, flags, ...) DFP_ISA_SIMD_##family(using arch_##id = arch;)
#include "kernels/isa.inc"
#undef DFP_ISA_PATH

namespace simd {

template <class A>
using vf = xsimd::batch<float, A>;
template <class A>
inline constexpr int width = int(vf<A>::size);

template <class A>
DFP_INLINE vf<A> load(const float* p) {
  return vf<A>::load_unaligned(p);
}
template <class A>
DFP_INLINE void store(float* p, const vf<A>& v) {
  v.store_unaligned(p);
}

// Lanes [lo, hi) from p[lo..hi), the others `pad`. p[i] is read only for i in [lo, hi).
template <class A>
DFP_INLINE vf<A> load_lanes(const float* p, int lo, int hi, float pad) {
  alignas(64) float t[width<A>];
  for (int i = 0; i < width<A>; ++i) t[i] = (i >= lo && i < hi) ? p[i] : pad;
  return vf<A>::load_aligned(t);
}
// Lanes [0, n) from p[0..n), the others 0, for 0 <= n <= W; nothing at or
// past p[n] is touched (masked loads where the ISA has them).
template <class A>
DFP_INLINE vf<A> load_first(const float* p, int n) {
#if defined(__AVX512F__)
  if constexpr (std::is_base_of_v<xsimd::avx512f, A>) {
    return vf<A>(_mm512_maskz_loadu_ps(__mmask16((1u << n) - 1u), p));
  }
#endif
#if defined(__AVX2__)
  if constexpr (std::is_base_of_v<xsimd::avx2, A>) {
    const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    return vf<A>(_mm256_maskload_ps(p, _mm256_cmpgt_epi32(_mm256_set1_epi32(n), lane)));
  }
#endif
  return load_lanes<A>(p, 0, n, 0.0f);
}
// Stores lanes [lo, hi) of v to p[lo..hi); nothing else is written.
template <class A>
DFP_INLINE void store_lanes(float* p, int lo, int hi, const vf<A>& v) {
  alignas(64) float t[width<A>];
  v.store_aligned(t);
  for (int i = lo; i < hi; ++i) p[i] = t[i];
}

// a * b + c, one rounding where the ISA has FMA (xsimd 8.1 has no fused
// path for AVX-512, so it is spelled out here), mul then add on SSE4.2.
template <class A>
DFP_INLINE vf<A> fmadd(const vf<A>& a, const vf<A>& b, const vf<A>& c) {
#if defined(__AVX512F__)
  if constexpr (std::is_base_of_v<xsimd::avx512f, A>) {
    return vf<A>(_mm512_fmadd_ps(a, b, c));
  } else
#endif
  {
    return xsimd::fma(a, b, c);
  }
}

// 1 / q for finite q != 0: the ISA's reciprocal estimate refined by
// Newton-Raphson, r' = r (2 - q r), to within about an ulp of the division.
// The activations divide once per vector, and a vector division is slow on
// some of the CPUs this runs on (on Intel's server cores VDIVPS zmm issues
// once per ~10 cycles, longer than the 13 fmas of the erf around it).
template <class A>
DFP_INLINE vf<A> recip(const vf<A>& q) {
  using V = vf<A>;
  const V two(2.0f);
#if defined(__AVX512F__)
  if constexpr (std::is_base_of_v<xsimd::avx512f, A>) {
    const V r(_mm512_rcp14_ps(q));  // 2^-14
    return r * fmadd<A>(-q, r, two);
  } else
#endif
#if defined(__AVX__)
  if constexpr (std::is_base_of_v<xsimd::avx, A>) {
    const V r(_mm256_rcp_ps(q));  // 1.5 * 2^-12
    return r * fmadd<A>(-q, r, two);
  } else
#endif
#if defined(__SSE2__)
  if constexpr (std::is_base_of_v<xsimd::sse2, A>) {
    const V r(_mm_rcp_ps(q));
    return r * fmadd<A>(-q, r, two);
  } else
#endif
#if defined(__aarch64__)
  if constexpr (std::is_base_of_v<xsimd::neon64, A>) {
    V r(vrecpeq_f32(q));  // 2^-8, two steps
    r = r * V(vrecpsq_f32(q, r));
    return r * V(vrecpsq_f32(q, r));
  } else
#endif
  {
    return V(1.0f) / q;
  }
}

// Horizontal reductions, each in one fixed lane order.
template <class A>
DFP_INLINE float hsum(const vf<A>& v) {
  return xsimd::hadd(v);
}
template <class A>
DFP_INLINE float hmax(const vf<A>& v) {
  alignas(64) float t[width<A>];
  v.store_aligned(t);
  float m = t[0];
  for (int i = 1; i < width<A>; ++i) m = t[i] > m ? t[i] : m;
  return m;
}

// Lane t = sum of the lanes of rows[t], t < W (a transposed reduction).
// xsimd 8.1's AVX-512 haddp returns its lanes out of order
// ([0 1 4 5 2 3 6 7 8 9 12 13 ...]), so AVX-512 folds each row to 8 lanes
// and reduces those with AVX hadd itself.
template <class A>
DFP_INLINE vf<A> hsum_rows(const vf<A>* rows) {
#if defined(__AVX512F__)
  if constexpr (std::is_base_of_v<xsimd::avx512f, A>) {
    auto eight = [&](int r0) {
      __m256 h[8];
      for (int t = 0; t < 8; ++t) {
        const __m512 v = rows[r0 + t];
        h[t] = _mm256_add_ps(_mm512_castps512_ps256(v), _mm512_extractf32x8_ps(v, 1));
      }
      const __m256 u0 = _mm256_hadd_ps(_mm256_hadd_ps(h[0], h[1]), _mm256_hadd_ps(h[2], h[3]));
      const __m256 u1 = _mm256_hadd_ps(_mm256_hadd_ps(h[4], h[5]), _mm256_hadd_ps(h[6], h[7]));
      // u0 = [r0 r1 r2 r3 | r0 r1 r2 r3] (low, high 128-bit halves), u1 for rows 4..7
      return _mm256_add_ps(_mm256_permute2f128_ps(u0, u1, 0x20), _mm256_permute2f128_ps(u0, u1, 0x31));
    };
    return vf<A>(_mm512_insertf32x8(_mm512_castps256_ps512(eight(0)), eight(8), 1));
  } else
#endif
  {
    return xsimd::haddp(rows);
  }
}

// Activations, same formulas as kernels/reference.cpp. Accuracy is that of
// the approximations below and of xsimd's exp (Cephes-derived, a few ulp);
// tests/kernels hold every path to the fp64 reference.
//
// erf as the rational minimax approximation XLA and Eigen use for float
// (odd degree-13 numerator over even degree-8 denominator on [-4, 4], the
// argument clamped there, where erf is +-1 to within 3.4e-7): 13 fmas and a
// division per vector, no exp and no branches. It replaced N. Juffa's
// two-branch erff (both branches and an exp evaluated per lane): GELU(erf)
// on 9216 floats went from 0.87 to 0.31 ns per element on the AVX-512 path
// (one binary, before and after; `bench_kernels --benchmark_filter=activate`
// measures it). Max |error| 3.3e-7, absolute and relative (2e6 points over
// [-10, 10] against std::erf); the GELU stays within a fifth of the tolerance
// tests/kernels holds it to.
template <class A>
DFP_INLINE vf<A> erf_fast(const vf<A>& a) {
  using V = vf<A>;
  const V x = xsimd::min(xsimd::max(a, V(-4.0f)), V(4.0f)), s = x * x;
  V p = V(-2.72614225801306e-10f);
  p = fmadd<A>(p, s, V(2.77068142495902e-08f));
  p = fmadd<A>(p, s, V(-2.10102402082508e-06f));
  p = fmadd<A>(p, s, V(-5.69250639462346e-05f));
  p = fmadd<A>(p, s, V(-7.34990630326855e-04f));
  p = fmadd<A>(p, s, V(-2.95459980854025e-03f));
  p = fmadd<A>(p, s, V(-1.60960333262415e-02f));
  V q = V(-1.45660718464996e-05f);
  q = fmadd<A>(q, s, V(-2.13374055278905e-04f));
  q = fmadd<A>(q, s, V(-1.68282697438203e-03f));
  q = fmadd<A>(q, s, V(-7.37332916720468e-03f));
  q = fmadd<A>(q, s, V(-1.42647390514189e-02f));
  return p * x * recip<A>(q);  // q <= -1.4e-2 on [-4, 4]: never 0
}
template <class A>
DFP_INLINE vf<A> gelu_erf(const vf<A>& x) {
  const vf<A> half(0.5f), one(1.0f), rsqrt2(0.70710678118654752440f);
  return half * x * (one + erf_fast<A>(x * rsqrt2));
}
// 0.5 x (1 + tanh(u)) = x sigmoid(2u) = x / (1 + exp(-2u)), u = k0 (x + k1 x^3):
// one exp and one reciprocal, where tanh costs an exp, a division and a
// polynomial branch. The exponent is capped at 80 so that 1 + exp stays
// finite for the reciprocal; for x << 0 the result is then x * 1.8e-35
// instead of -0, both far inside the tolerance.
template <class A>
DFP_INLINE vf<A> gelu_tanh(const vf<A>& x) {
  const vf<A> one(1.0f), k0(-2.0f * 0.79788456080286535588f), k1(0.044715f);
  const vf<A> m2u = xsimd::min(k0 * x * fmadd<A>(k1, x * x, one), vf<A>(80.0f));
  return x * recip<A>(one + xsimd::exp(m2u));
}
template <class A>
DFP_INLINE vf<A> silu(const vf<A>& x) {
  return x * recip<A>(vf<A>(1.0f) + xsimd::exp(xsimd::min(-x, vf<A>(80.0f))));
}
// f(fn) with `act` as an inlinable function object vf<A> -> vf<A>: the
// switch on the activation is taken once per call of the caller (a GEMM
// tile, an activate() call), not once per vector.
template <class A, class F>
DFP_INLINE void with_activation(Act act, F&& f) {
  using V = vf<A>;
  switch (act) {
    case Act::none: return f([](const V& v) { return v; });
    case Act::gelu_erf: return f([](const V& v) { return gelu_erf<A>(v); });
    case Act::gelu_tanh: return f([](const V& v) { return gelu_tanh<A>(v); });
    case Act::silu: return f([](const V& v) { return silu<A>(v); });
  }
}

// exp over the whole float range. xsimd 8.1's float exp returns +inf from
// 88.376 on, short of ln(FLT_MAX) = 88.7228; there exp(x) = exp(x / 2)^2
// (x / 2 exact, about 2.5 ulp), taken only when a lane needs it.
template <class A>
DFP_INLINE vf<A> exp_full(const vf<A>& x) {
  const vf<A> y = xsimd::exp(x);
  const auto high = x > vf<A>(88.0f);
  if (!xsimd::any(high)) return y;
  const vf<A> h = xsimd::exp(x * vf<A>(0.5f));
  return xsimd::select(high, h * h, y);
}

// n-lane loops with the tail done by the same vector code on a padded copy,
// so element i gets the same bits wherever it falls.
template <class A, class F>
DFP_INLINE void map(int n, const float* x, float* y, F f) {
  constexpr int W = width<A>;
  int i = 0;
  for (; i + W <= n; i += W) store<A>(y + i, f(load<A>(x + i)));
  if (i < n) store_lanes<A>(y + i, 0, n - i, f(load_lanes<A>(x + i, 0, n - i, 0.0f)));
}

}  // namespace simd
}  // namespace dfp::kernels
