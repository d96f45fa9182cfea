// Fixed-shape fused linear layers with bf16 GEMM inputs (docs/precision.md):
// the kernels of the generated avx512bf16 sets (codegen/), for units built
// with the avx512 path's flags and -mavx512bf16 only. The shape, the A side,
// the activation and the store are compile-time constants, as in
// kernels/f32-linear-fixed.h, whose A side and epilogue these are:
//
//   y[r, n0:n1] = store(act(bf16(A[r, :]) . W^T[:, n0:n1] + bias + row_bias[r]))
//
// * A side: the rows of x, or LayerNorm'd and adaLN-modulated into the L1
//   tile (f32-linear-fixed.h's a_side, the same bits), then rounded to bf16
//   pairs once per row tile (VCVTNE2PS2BF16, round to nearest even) into a
//   second L1 tile that every column block of the row tile reads; the
//   run-time-sized kernel (kernels/bf16-gemm-avx512bf16.cpp) rounds per
//   column block.
// * B side: pack_linear_bf16's k-pair panels ([N/16][K/2][16][2]: a 64-byte
//   row per pair of k, the odd K's last pair zero).
// * Register tile: MR rows x NV panels of fp32 accumulators (the generator
//   picks it for VDPBF16PS: up to 24 accumulators, codegen/main.cpp); per
//   pair of k, NV panel loads, MR broadcasts of a row's pair, MR x NV
//   VDPBF16PS; panels prefetched 16 pairs ahead.
// * Epilogue: f32-linear-fixed.h's finish() on the fp32 sums.
//
// Each output is the run-time-sized bf16 kernel's VDPBF16PS chain over the
// pairs q = 0..K/2-1 from 0 with the same epilogue, so the bits are those of
// kernels::linear on bf16 weights bound for avx512bf16
// (tests/codegen/test_linears.cpp). A layer whose weights are not bound as
// k-pair panels (an fp32 part of a model with one part in bf16, or weights
// bound for the emulated path) runs kernels::linear instead.
#pragma once

#if !defined(__AVX512BF16__)
#error "kernels/bf16-linear-fixed.h needs -mavx512bf16 (the avx512bf16 kernel sets only)"
#endif

#include <immintrin.h>

#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "kernels/f32-linear-fixed.h"

namespace dfp::kernels::fixed {

namespace bf16_detail {

constexpr int pairs(int k) { return (k + 1) / 2; }
// Pairs per row of the rounded A tile: whole 16-pair vectors.
constexpr int tile_pairs(int k) { return (pairs(k) + 15) / 16 * 16; }

// Rows [0, R) of a (row stride lda, K columns) as bf16 pairs, t[R][tile_pairs(K)],
// zero past K.
template <int R, int K>
DFP_INLINE void round_rows(const float* a, std::size_t lda, std::uint32_t* t) {
  constexpr int KT = tile_pairs(K);
#pragma GCC unroll 12
  for (int i = 0; i < R; ++i) {
    const float* ar = a + std::size_t(i) * lda;
    std::uint32_t* tr = t + i * KT;
#pragma GCC unroll 4
    for (int k0 = 0; k0 < 2 * KT; k0 += 32) {
      const int kk = K - k0;
      const __mmask16 m0 = kk >= 16 ? __mmask16(0xffff) : kk > 0 ? __mmask16((1u << kk) - 1u) : __mmask16(0);
      const __mmask16 m1 = kk >= 32 ? __mmask16(0xffff) : kk > 16 ? __mmask16((1u << (kk - 16)) - 1u) : __mmask16(0);
      const __m512 lo = _mm512_maskz_loadu_ps(m0, ar + k0);
      const __m512 hi = _mm512_maskz_loadu_ps(m1, ar + k0 + 16);
      // Pair j holds a[k0 + 2j] (low half) and a[k0 + 2j + 1].
      _mm512_store_si512(reinterpret_cast<__m512i*>(tr + k0 / 2), reinterpret_cast<__m512i>(_mm512_cvtne2ps_pbh(hi, lo)));
    }
  }
}

// acc = the MR rows' pairs . NV panels from b (panel j at b + j * PS), q = 0..KP-1 in order.
template <int MR, int NV, int K>
DFP_INLINE void tile(const std::uint32_t* a, const std::uint16_t* b, __m512 (&acc)[MR][NV]) {
  constexpr int KP = pairs(K), KT = tile_pairs(K);
  constexpr std::size_t PS = std::size_t(KP) * 32;  // bf16 values per panel
#pragma GCC unroll 16
  for (int i = 0; i < MR; ++i)
#pragma GCC unroll 8
    for (int j = 0; j < NV; ++j) acc[i][j] = _mm512_setzero_ps();
#pragma GCC unroll 2
  for (int q = 0; q < KP; ++q) {
    __m512bh bv[NV];
#pragma GCC unroll 8
    for (int j = 0; j < NV; ++j) {
      bv[j] = reinterpret_cast<__m512bh>(_mm512_loadu_si512(reinterpret_cast<const void*>(b + j * PS + std::size_t(q) * 32)));
      __builtin_prefetch(b + j * PS + std::size_t(q + 16) * 32, 0, 3);
    }
#pragma GCC unroll 16
    for (int i = 0; i < MR; ++i) {
      const __m512bh ab = reinterpret_cast<__m512bh>(_mm512_set1_epi32(int(a[i * KT + q])));
#pragma GCC unroll 8
      for (int j = 0; j < NV; ++j) acc[i][j] = _mm512_dpbf16_ps(acc[i][j], ab, bv[j]);
    }
  }
}

// R rows (R <= L::MR) of the rounded tile `a`, columns [n0, n1) (multiples of 16).
template <class A, class L, int R>
DFP_INLINE void rows(const std::uint32_t* a, const LinearArgs& g, int r0, int n0, int n1) {
  static_assert(simd::width<A> == 16, "the avx512 path's vectors are the panels");
  constexpr std::size_t PS = std::size_t(pairs(L::K)) * 32;
  Epilogue e = g.e;
  if (e.row_bias) e.row_bias += r0;
  const float* gate = L::store == Store::gated ? e.gate + std::size_t(r0) * e.ldg : nullptr;
  float* y = g.y + std::size_t(r0) * g.ldy;
  auto act = [](const simd::vf<A>& v) { return linear_detail::activation<A, L::act>(v); };
  auto block = [&](auto nv, int nc) {
    constexpr int NV = decltype(nv)::value;
    __m512 acc[R][NV];
    tile<R, NV, L::K>(a, g.w.wt_bf16 + std::size_t(nc / 16) * PS, acc);
    simd::vf<A> v[R][NV];
#pragma GCC unroll 16
    for (int i = 0; i < R; ++i)
#pragma GCC unroll 8
      for (int j = 0; j < NV; ++j) v[i][j] = simd::vf<A>(acc[i][j]);
    linear_detail::finish<A, L, R, NV>(v, nc, g.w.bias, e, y, g.ldy, gate, act);
  };
  int nc = n0;
  for (; nc + L::NV * 16 <= n1; nc += L::NV * 16) block(std::integral_constant<int, L::NV>{}, nc);
  for (; nc < n1; nc += 16) block(std::integral_constant<int, 1>{}, nc);
}

template <class A, class L, int R>
DFP_INLINE void row_tile(const LinearArgs& g, int r0, float* ftile, std::uint32_t* btile) {
  if constexpr (L::a_side == ASide::layernorm) {
    round_rows<R, L::K>(linear_detail::a_side<A, L, R>(g, r0, ftile), std::size_t(L::K), btile);
  } else {
    round_rows<R, L::K>(g.x + std::size_t(r0) * g.ldx, std::size_t(g.ldx), btile);
  }
  for (int r = 0; r < g.ranges; ++r) rows<A, L, R>(btile, g, r0, g.n0 + r * g.range_stride, g.n1 + r * g.range_stride);
}

template <class A, class L, int R>
DFP_INLINE void row_tail(int r, const LinearArgs& g, int r0, float* ftile, std::uint32_t* btile) {
  if constexpr (R >= 1) {
    if (r == R) {
      row_tile<A, L, R>(g, r0, ftile, btile);
    } else {
      row_tail<A, L, R - 1>(r, g, r0, ftile, btile);
    }
  }
}

}  // namespace bf16_detail

template <class A, class L>
void linear_bf16(const LinearArgs& g) {
  using namespace bf16_detail;
  if (!g.w.wt_bf16) {  // not k-pair panels: fp32 weights, or bf16 values bound for the emulated path
    kernels::linear(g);
    return;
  }
  constexpr int MR = L::MR;
  const int m = L::M ? L::M : g.m;
  alignas(64) float ftile[L::a_side == ASide::layernorm ? MR * L::K : 16];
  alignas(64) std::uint32_t btile[MR * tile_pairs(L::K)];
  int r0 = 0;
  for (; r0 + MR <= m; r0 += MR) row_tile<A, L, MR>(g, r0, ftile, btile);
  if constexpr (L::M) {
    constexpr int rest = L::M % MR;
    if constexpr (rest) row_tile<A, L, rest>(g, r0, ftile, btile);
  } else {
    if (r0 < m) row_tail<A, L, MR - 1>(m - r0, g, r0, ftile, btile);
  }
}

}  // namespace dfp::kernels::fixed
