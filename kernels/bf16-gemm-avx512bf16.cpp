// bf16_gemm__avx512bf16: the bf16 GEMM (kernels/bf16.h) with AVX512-BF16.
// This unit alone is compiled with the avx512 path's flags and -mavx512bf16
// (kernels/CMakeLists.txt); dispatch.cpp calls it only where the CPU has
// AVX512-BF16.
//
// Shape: the fp32 gemm's register tiles (up to 12 rows x 2 vectors, 24
// accumulators; 4 vectors for up to 4 rows), each vector one 16-column
// k-pair panel. Per 32 k the tile's rows of x are rounded to bf16 pairs
// (VCVTNE2PS2BF16, round to nearest even) into a stack tile; per pair of k,
// NV loads of the panels, MR broadcasts of a row's pair and MR x NV
// VDPBF16PS (each adds the two products of a pair to an fp32 lane). The sums
// then go through the fp32 gemm's own epilogue (f32_gemm_epilogue__avx512):
// bias, row bias, act, gate/residual as the fp32 path applies them.
#include <immintrin.h>

#include <cstddef>
#include <cstdint>

#include "kernels/bf16.h"
#include "kernels/kernel-table.h"

#if defined(__GNUC__)
#define DFP_BF16_INLINE inline __attribute__((always_inline))
#else
#define DFP_BF16_INLINE inline
#endif

namespace dfp::kernels {
namespace {

constexpr int W = 16;
constexpr int kMaxRows = 12;
constexpr int vectors_for_rows(int rows) { return rows <= 4 ? 4 : 2; }

// Rows [0, MR) of x at columns [k0, k0 + kk), kk <= 32, as 16 bf16 pairs
// each (zero past kk).
template <int MR>
DFP_BF16_INLINE void round_rows(const float* x, int ldx, int k0, int kk, std::uint32_t (&a)[MR][16]) {
  const __mmask16 m0 = kk >= 16 ? __mmask16(0xffff) : __mmask16((1u << kk) - 1u);
  const __mmask16 m1 = kk >= 32 ? __mmask16(0xffff) : kk > 16 ? __mmask16((1u << (kk - 16)) - 1u) : __mmask16(0);
#pragma GCC unroll 12
  for (int i = 0; i < MR; ++i) {
    const float* xr = x + std::size_t(i) * ldx + k0;
    const __m512 lo = _mm512_maskz_loadu_ps(m0, xr);
    const __m512 hi = _mm512_maskz_loadu_ps(m1, xr + 16);
    // Element j of the result is x[k0 + j]: lo fills the low 16, hi the high.
    _mm512_store_si512(reinterpret_cast<__m512i*>(a[i]), reinterpret_cast<__m512i>(_mm512_cvtne2ps_pbh(hi, lo)));
  }
}

template <int MR, int NV>
DFP_BF16_INLINE void block(int nc, int lo, int hi, const float* x, int ldx, const PackedLinear& w, const Epilogue& e,
                           float* y, int ldy, const float* gate) {
  const std::size_t pstride = std::size_t(kpairs(w.k)) * 2 * W;  // bf16 values per panel
  const std::uint16_t* wb = w.wt_bf16 + std::size_t(nc / W) * pstride;
  __m512 acc[MR][NV];
#pragma GCC unroll 12
  for (int i = 0; i < MR; ++i)
#pragma GCC unroll 4
    for (int j = 0; j < NV; ++j) acc[i][j] = _mm512_setzero_ps();
  alignas(64) std::uint32_t a[MR][16];
  for (int k0 = 0; k0 < w.k; k0 += 32) {
    const int kk = w.k - k0 < 32 ? w.k - k0 : 32;
    round_rows<MR>(x, ldx, k0, kk, a);
    const int np = (kk + 1) / 2;
    const std::uint16_t* wk = wb + std::size_t(k0 / 2) * 2 * W;
    for (int q = 0; q < np; ++q, wk += 2 * W) {
      __m512bh wv[NV];
#pragma GCC unroll 4
      for (int j = 0; j < NV; ++j)
        wv[j] = reinterpret_cast<__m512bh>(_mm512_loadu_si512(reinterpret_cast<const void*>(wk + j * pstride)));
#pragma GCC unroll 12
      for (int i = 0; i < MR; ++i) {
        const __m512bh xb = reinterpret_cast<__m512bh>(_mm512_set1_epi32(int(a[i][q])));
#pragma GCC unroll 4
        for (int j = 0; j < NV; ++j) acc[i][j] = _mm512_dpbf16_ps(acc[i][j], xb, wv[j]);
      }
    }
  }
  alignas(64) float t[MR * NV * W];
#pragma GCC unroll 12
  for (int i = 0; i < MR; ++i)
#pragma GCC unroll 4
    for (int j = 0; j < NV; ++j) _mm512_store_ps(t + (i * NV + j) * W, acc[i][j]);
  f32_gemm_epilogue__avx512(MR, NV, lo, hi, t, nc, w.bias, e, y, ldy, gate);
}

// MR rows, columns [n0, n1): whole NV-vector blocks, then single vectors;
// a vector only partly inside [n0, n1) stores only its lanes inside (the
// panels are zero padded, so every load is a full vector).
template <int MR>
void rows(const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y, int ldy, int n0, int n1,
          const float* gate) {
  constexpr int NV = vectors_for_rows(MR);
  int nc = n0 / W * W;
  if (nc < n0) {
    block<MR, 1>(nc, n0 - nc, n1 - nc < W ? n1 - nc : W, x, ldx, w, e, y, ldy, gate);
    nc += W;
  }
  for (; nc + NV * W <= n1; nc += NV * W) block<MR, NV>(nc, 0, W, x, ldx, w, e, y, ldy, gate);
  for (; nc + W <= n1; nc += W) block<MR, 1>(nc, 0, W, x, ldx, w, e, y, ldy, gate);
  if (nc < n1) block<MR, 1>(nc, 0, n1 - nc, x, ldx, w, e, y, ldy, gate);
}

template <int MR>
void rows_tail(int r, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y, int ldy, int n0,
               int n1, const float* gate) {
  if constexpr (MR >= 1) {
    if (r == MR) {
      rows<MR>(x, ldx, w, e, y, ldy, n0, n1, gate);
    } else {
      rows_tail<MR - 1>(r, x, ldx, w, e, y, ldy, n0, n1, gate);
    }
  }
}

}  // namespace

void bf16_gemm__avx512bf16(int m, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y,
                           int ldy, int n0, int n1) {
  if (m <= 0 || n0 >= n1) return;
  const bool gated = e.accumulate && e.gate;
  Epilogue ei = e;  // row_bias moved to the row tile's first row
  int i = 0;
  for (; i + kMaxRows <= m; i += kMaxRows) {
    if (e.row_bias) ei.row_bias = e.row_bias + i;
    rows<kMaxRows>(x + std::size_t(i) * ldx, ldx, w, ei, y + std::size_t(i) * ldy, ldy, n0, n1,
                   gated ? e.gate + std::size_t(i) * e.ldg : nullptr);
  }
  if (i < m) {
    if (e.row_bias) ei.row_bias = e.row_bias + i;
    rows_tail<kMaxRows - 1>(m - i, x + std::size_t(i) * ldx, ldx, w, ei, y + std::size_t(i) * ldy, ldy, n0, n1,
                            gated ? e.gate + std::size_t(i) * e.ldg : nullptr);
  }
}

}  // namespace dfp::kernels
