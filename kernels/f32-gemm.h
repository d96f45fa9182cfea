// f32 GEMM with fused epilogue, Y[m, n0:n1] = epilogue(X[m, :] . W^T[:, n0:n1]),
// for one xsimd architecture. Instantiated in f32-gemm-<isa>.cpp (kernels/CMakeLists.txt).
//
// Shape: an MR x NV register tile (MR rows of X, NV vectors of W^T columns).
// Per k: NV loads of W^T[k][n..], MR broadcasts of X[i][k], MR*NV fma.
//   AVX-512: up to 12 rows x 2 vectors (32 columns), 24 accumulators of 32 zmm
//   AVX2:    up to  6 rows x 2 vectors (16 columns), 12 of 16 ymm
//   SSE4.2:  up to  4 rows x 2 vectors ( 8 columns),  8 of 16 xmm
// Row tiles with few rows use 4 vectors so enough fma chains stay in flight.
// 12 rows cover the decoder's M <= 12 in one pass over the weights.
//
// W^T in pack_linear's panels is read in full vectors (the padding columns
// are zero); a row-major [K][ldw] right operand with ldw = packed_ld(n) too,
// any other ldw >= n (e.g. activations as the right operand) has its
// right-edge vector loaded lane-exact so no column past n is read.
// Column blocks start at multiples of the vector width; a vector
// only partly inside [n0, n1) is finished through a stack tile and only its
// lanes in [n0, n1) are stored. Each output value is the same sequence of
// operations wherever it falls (fma over k = 0..K-1 from 0, + bias, act,
// gate/accumulate), so results do not depend on n0/n1 or on how rows are tiled.
#pragma once

#include "kernels/simd.h"

namespace dfp::kernels {

struct f32_gemm {
  template <class Arch>
  void operator()(Arch, int m, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y,
                  int ldy, int n0, int n1) const;
};

#define DFP_F32_GEMM_INSTANCE(A)                                                                            \
  void f32_gemm::operator()<A>(A, int m, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, \
                               float* y, int ldy, int n0, int n1) const

// One instance per xsimd path (kernels/isa.inc), each in its own unit.
#define DFP_ISA_PATH(id, name, family, arch, flags, ...) \
  DFP_ISA_SIMD_##family(extern template DFP_F32_GEMM_INSTANCE(arch_##id);)
#include "kernels/isa.inc"
#undef DFP_ISA_PATH

namespace gemm_detail {

template <class A>
inline constexpr int kMaxRows = simd::width<A> >= 16 ? 12 : simd::width<A> >= 8 ? 6 : 4;

template <class A>
constexpr int vectors_for_rows(int rows) {
  constexpr int W = simd::width<A>;
  if (W >= 16) return rows <= 4 ? 4 : 2;
  if (W >= 8) return rows <= 3 ? 4 : 2;
  return rows <= 2 ? 4 : 2;
}

// Where vector j of the column block starting at column nc (a multiple of W)
// sits, as offsets from column nc's element of row 0 (see PackedLinear), and
// the lines to prefetch while the block is read: in panels, the same stream
// kAheadRows rows ahead; in a row-major matrix, the same rows of the next
// column block (their lines sit next to the ones loaded now).
template <class A, int NV>
struct BlockAddr {
  static constexpr int W = simd::width<A>;
  static constexpr int kLines = (NV * W + 15) / 16;  // 64-byte lines per row of the block
  static constexpr int kAheadRows = 16;
  const float* base;
  int off[NV];
  const float* pf[kLines];
  DFP_INLINE BlockAddr(const PackedLinear& w, int nc) {
    const int o = nc % 16;
    base = w.wt + std::size_t(nc / 16) * w.pstride + o;
    const bool panel = w.pstride != 16;
#pragma GCC unroll 8
    for (int j = 0; j < NV; ++j) off[j] = (o + j * W) / 16 * w.pstride + (o + j * W) % 16 - o;
#pragma GCC unroll 4
    for (int l = 0; l < kLines; ++l)
      pf[l] = panel ? base + l * w.pstride + std::size_t(kAheadRows) * w.ldw : base + NV * W + 16 * l;
  }
};

// acc[i][j] = sum_{k} x[i*ldx + k] * (vector j of row k of the block), k in
// order, from 0, while the lines of BlockAddr::pf are prefetched into L2
// (prefetches never fault; past the end they are dropped).
// kEdge: only the first `edge` columns exist (a right operand not padded to
// packed_ld), so they are loaded lane-exact.
template <class A, int MR, int NV, bool kEdge = false>
DFP_INLINE void tile(int kdim, const float* x, int ldx, BlockAddr<A, NV> b, int ldw, simd::vf<A> (&acc)[MR][NV],
                     int edge = 0) {
  using V = simd::vf<A>;
  const float* xr[MR];
#pragma GCC unroll 16
  for (int i = 0; i < MR; ++i) xr[i] = x + i * ldx;
#pragma GCC unroll 16
  for (int i = 0; i < MR; ++i)
#pragma GCC unroll 8
    for (int j = 0; j < NV; ++j) acc[i][j] = V(0.0f);
  const float* w = b.base;
  for (int k = 0; k < kdim; ++k) {
    V wv[NV];
#pragma GCC unroll 8
    for (int j = 0; j < NV; ++j)
      wv[j] = kEdge ? simd::load_first<A>(w + b.off[j], edge) : simd::load<A>(w + b.off[j]);
#pragma GCC unroll 4
    for (int l = 0; l < BlockAddr<A, NV>::kLines; ++l) {
      __builtin_prefetch(b.pf[l], 0, 2);
      b.pf[l] += ldw;
    }
    w += ldw;
#pragma GCC unroll 16
    for (int i = 0; i < MR; ++i) {
      const V xb(xr[i][k]);
#pragma GCC unroll 8
      for (int j = 0; j < NV; ++j) acc[i][j] = simd::fmadd<A>(xb, wv[j], acc[i][j]);
    }
  }
}

// Epilogue of `rows` x `nvec` vectors held in t[rows][nvec*W], written to
// columns [nc, nc + nvec*W) of y, except that only lanes [lo, hi) are
// touched when nvec == 1 and the vector is partial. One function for full and
// partial vectors, so both round identically. `act` is the activation,
// inlined: the switch on Epilogue::act is taken once per tile, not per vector.
template <class A, class F>
DFP_INLINE void epilogue_with(int rows, int nvec, int lo, int hi, const float* t, int nc, const float* bias,
                              const Epilogue& e, float* y, int ldy, const float* gate, F act) {
  using V = simd::vf<A>;
  constexpr int W = simd::width<A>;
  const bool full = lo == 0 && hi == W;
  for (int j = 0; j < nvec; ++j) {
    const int c = nc + j * W;
    V b(0.0f);
    if (bias) b = full ? simd::load<A>(bias + c) : simd::load_lanes<A>(bias + c, lo, hi, 0.0f);
    for (int i = 0; i < rows; ++i) {
      V v = simd::load<A>(t + i * nvec * W + j * W);
      if (bias) v = v + b;
      if (e.row_bias) v = v + V(e.row_bias[i]);
      v = act(v);
      float* yp = y + std::size_t(i) * ldy + c;
      if (e.accumulate) {
        const V y0 = full ? simd::load<A>(yp) : simd::load_lanes<A>(yp, lo, hi, 0.0f);
        if (gate) {
          const float* gp = gate + std::size_t(i) * e.ldg + c;
          const V g = full ? simd::load<A>(gp) : simd::load_lanes<A>(gp, lo, hi, 0.0f);
          v = y0 + g * v;
        } else {
          v = y0 + v;
        }
      }
      if (full) {
        simd::store<A>(yp, v);
      } else {
        simd::store_lanes<A>(yp, lo, hi, v);
      }
    }
  }
}

template <class A>
void epilogue(int rows, int nvec, int lo, int hi, const float* t, int nc, const float* bias, const Epilogue& e,
              float* y, int ldy, const float* gate) {
  simd::with_activation<A>(
      e.act, [&](auto act) { epilogue_with<A>(rows, nvec, lo, hi, t, nc, bias, e, y, ldy, gate, act); });
}

template <class A, int MR, int NV, bool kEdge = false>
DFP_INLINE void block(int nc, int lo, int hi, const float* x, int ldx, const PackedLinear& w, const Epilogue& e,
                      float* y, int ldy, const float* gate) {
  constexpr int W = simd::width<A>;
  simd::vf<A> acc[MR][NV];
  tile<A, MR, NV, kEdge>(w.k, x, ldx, BlockAddr<A, NV>(w, nc), w.ldw, acc, w.n - nc);
  alignas(64) float t[MR * NV * W];
#pragma GCC unroll 16
  for (int i = 0; i < MR; ++i)
#pragma GCC unroll 8
    for (int j = 0; j < NV; ++j) simd::store<A>(t + (i * NV + j) * W, acc[i][j]);
  epilogue<A>(MR, NV, lo, hi, t, nc, w.bias, e, y, ldy, gate);
}

// MR rows, columns [n0, n1).
template <class A, int MR>
void rows(const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y, int ldy, int n0, int n1,
          const float* gate) {
  constexpr int W = simd::width<A>;
  constexpr int NV = vectors_for_rows<A>(MR);
  // A vector only partly inside [n0, n1): full loads when W^T is padded as
  // pack_linear pads it, lane-exact ones when it is not and the vector
  // reaches past column n.
  const bool padded = w.pstride != 16 || w.ldw == packed_ld(w.n);
  auto partial = [&](int nc, int lo, int hi) {
    if (padded || nc + W <= w.n) {
      block<A, MR, 1>(nc, lo, hi, x, ldx, w, e, y, ldy, gate);
    } else {
      block<A, MR, 1, true>(nc, lo, hi, x, ldx, w, e, y, ldy, gate);
    }
  };
  int nc = n0 / W * W;
  if (nc < n0) {  // leading vector only partly inside
    partial(nc, n0 - nc, n1 - nc < W ? n1 - nc : W);
    nc += W;
  }
  for (; nc + NV * W <= n1; nc += NV * W) block<A, MR, NV>(nc, 0, W, x, ldx, w, e, y, ldy, gate);
  for (; nc + W <= n1; nc += W) block<A, MR, 1>(nc, 0, W, x, ldx, w, e, y, ldy, gate);
  if (nc < n1) partial(nc, 0, n1 - nc);
}

template <class A, int MR>
DFP_INLINE void rows_tail(int r, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y,
                          int ldy, int n0, int n1, const float* gate) {
  if constexpr (MR >= 1) {
    if (r == MR) {
      rows<A, MR>(x, ldx, w, e, y, ldy, n0, n1, gate);
    } else {
      rows_tail<A, MR - 1>(r, x, ldx, w, e, y, ldy, n0, n1, gate);
    }
  }
}

}  // namespace gemm_detail

template <class A>
void f32_gemm::operator()(A, int m, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y,
                          int ldy, int n0, int n1) const {
  constexpr int MR = gemm_detail::kMaxRows<A>;
  if (m <= 0 || n0 >= n1) return;
  const bool gated = e.accumulate && e.gate;
  Epilogue ei = e;  // row_bias moved to the row tile's first row
  int i = 0;
  for (; i + MR <= m; i += MR) {
    if (e.row_bias) ei.row_bias = e.row_bias + i;
    gemm_detail::rows<A, MR>(x + std::size_t(i) * ldx, ldx, w, ei, y + std::size_t(i) * ldy, ldy, n0, n1,
                             gated ? e.gate + std::size_t(i) * e.ldg : nullptr);
  }
  if (i < m) {
    if (e.row_bias) ei.row_bias = e.row_bias + i;
    gemm_detail::rows_tail<A, MR - 1>(m - i, x + std::size_t(i) * ldx, ldx, w, ei, y + std::size_t(i) * ldy, ldy,
                                      n0, n1, gated ? e.gate + std::size_t(i) * e.ldg : nullptr);
  }
}

}  // namespace dfp::kernels
