// Fixed-shape fused linear layers, f32, for one xsimd architecture: the GEMM
// micro-kernels of the generated kernel sets (codegen/), in which K, N, the
// register tile, the A side, the activation and the store are compile-time
// constants. Included only by units built with an ISA's -m flags (the
// generated sets, the tests' and benchmarks' per-ISA units).
//
//   y[r, n0:n1] = store(act(A[r, :] . W^T[:, n0:n1] + bias + row_bias[r]))
//
// * A side: the rows of x as they are (read in place when their stride is K,
//   else copied into an L1 tile), or LayerNorm'd and adaLN-modulated row by
//   row into the L1 tile (kernels/f32-layernorm.h's rows, the same bits as
//   layernorm()); the micro-kernel broadcasts A[i][k] at constant offsets.
// * B side: pack_linear's 16-column panels (pstride 16 K), or a row-major
//   [K][LDB] right operand (activations, as in the mixer's token MLPs).
// * Register tile: MR rows x NV vectors of accumulators; per k, NV loads of
//   B, MR broadcasts of A, MR * NV fmas; panels are prefetched 16 rows ahead
//   in their stream (the decoder's weights come from L3).
// * Epilogue in registers before the single store: + bias, + row bias, act,
//   then y = v, y += v or y += gate (.) v, in the same order and rounding as
//   the run-time-sized gemm, so each output has the same bits as there (each
//   is the same fma chain over k = 0..K-1 from 0).
//
// Columns [n0, n1) are multiples of the vector width W and N % 16 == 0; the
// generator only emits shapes that satisfy that.
#pragma once

#include "kernels/f32-layernorm.h"
#include "kernels/simd.h"

namespace dfp::kernels::fixed {

// One linear layer's compile-time shape. M = 0: the row count is a run-time
// argument (LinearArgs::m); LDB = 0: B is pack_linear's panels.
template <int M_, int K_, int N_, int MR_, int NV_, ASide A_, Act Act_, Store S_, int LDB_ = 0, bool BF16_ = false>
struct Linear {
  static constexpr int M = M_, K = K_, N = N_, MR = MR_, NV = NV_, LDB = LDB_;
  // bf16 GEMM inputs (kernels/bf16-linear-fixed.h; pack_linear_bf16's k-pair panels).
  static constexpr bool bf16 = BF16_;
  static constexpr ASide a_side = A_;
  static constexpr Act act = Act_;
  static constexpr Store store = S_;
  static_assert(K > 0 && N > 0 && N % 16 == 0 && MR > 0 && NV > 0, "shape the generator never emits");
  static_assert(!BF16_ || LDB_ == 0, "a bf16 kernel reads panels");
};

// The bf16 kernel of a bf16 shape: defined in kernels/bf16-linear-fixed.h, which
// only the units built with AVX512-BF16 (the avx512bf16 sets) include.
template <class A, class L>
void linear_bf16(const LinearArgs& g);

namespace linear_detail {

// acc = A[MR][K] (row stride K) . B columns of one block, k = 0..K-1 in order.
// b: the block's column nc of row 0; vector j sits at b + off(j) + k * KS.
template <class A, int MR, int NV, int K, int KS, int PS, bool kPrefetch>
DFP_INLINE void tile(const float* a, const float* b, simd::vf<A> (&acc)[MR][NV]) {
  using V = simd::vf<A>;
  constexpr int W = simd::width<A>;
  constexpr int kLines = (NV * W + 15) / 16;
#pragma GCC unroll 16
  for (int i = 0; i < MR; ++i)
#pragma GCC unroll 8
    for (int j = 0; j < NV; ++j) acc[i][j] = V(0.0f);
#pragma GCC unroll 2
  for (int k = 0; k < K; ++k) {
    V bv[NV];
#pragma GCC unroll 8
    for (int j = 0; j < NV; ++j) bv[j] = simd::load<A>(b + (j * W) / 16 * PS + (j * W) % 16 + k * KS);
    if constexpr (kPrefetch) {
#pragma GCC unroll 4
      for (int l = 0; l < kLines; ++l) __builtin_prefetch(b + l * PS + (k + 16) * KS, 0, 3);
    }
#pragma GCC unroll 16
    for (int i = 0; i < MR; ++i) {
      const V ab(a[i * K + k]);
#pragma GCC unroll 8
      for (int j = 0; j < NV; ++j) acc[i][j] = simd::fmadd<A>(ab, bv[j], acc[i][j]);
    }
  }
}

// The epilogue of one tile, in registers: rows [0, MR) of columns
// [nc, nc + NV * W).
template <class A, class L, int MR, int NV, class F>
DFP_INLINE void finish(simd::vf<A> (&acc)[MR][NV], int nc, const float* bias, const Epilogue& e, float* y, int ldy,
                       const float* gate, F act) {
  using V = simd::vf<A>;
  constexpr int W = simd::width<A>;
  V bv[NV];
#pragma GCC unroll 8
  for (int j = 0; j < NV; ++j) bv[j] = bias ? simd::load<A>(bias + nc + j * W) : V(0.0f);
#pragma GCC unroll 16
  for (int i = 0; i < MR; ++i) {
    float* yr = y + std::size_t(i) * ldy + nc;
#pragma GCC unroll 8
    for (int j = 0; j < NV; ++j) {
      V v = acc[i][j];
      if (bias) v = v + bv[j];
      if (e.row_bias) v = v + V(e.row_bias[i]);
      v = act(v);
      if constexpr (L::store == Store::accumulate) {
        v = simd::load<A>(yr + j * W) + v;
      } else if constexpr (L::store == Store::gated) {
        v = simd::load<A>(yr + j * W) + simd::load<A>(gate + std::size_t(i) * e.ldg + nc + j * W) * v;
      }
      simd::store<A>(yr + j * W, v);
    }
  }
}

// The act of L as an inlinable function object.
template <class A, Act act>
DFP_INLINE simd::vf<A> activation(const simd::vf<A>& v) {
  if constexpr (act == Act::gelu_erf) {
    return simd::gelu_erf<A>(v);
  } else if constexpr (act == Act::gelu_tanh) {
    return simd::gelu_tanh<A>(v);
  } else if constexpr (act == Act::silu) {
    return simd::silu<A>(v);
  } else {
    return v;
  }
}

// MR' = R rows (R <= L::MR) at A tile `a`, columns [n0, n1).
template <class A, class L, int R>
DFP_INLINE void rows(const float* a, const LinearArgs& g, int r0, int n0, int n1) {
  constexpr int W = simd::width<A>;
  constexpr int K = L::K;
  constexpr int KS = L::LDB ? L::LDB : 16;
  constexpr int PS = L::LDB ? 16 : 16 * K;
  constexpr bool kPanels = L::LDB == 0;
  static_assert(!kPanels || L::NV * W % 16 == 0, "a block of panels is whole panels");
  Epilogue e = g.e;
  if (e.row_bias) e.row_bias += r0;
  const float* gate = L::store == Store::gated ? e.gate + std::size_t(r0) * e.ldg : nullptr;
  float* y = g.y + std::size_t(r0) * g.ldy;
  auto act = [](const simd::vf<A>& v) { return activation<A, L::act>(v); };
  auto col = [&](int nc) { return g.w.wt + std::size_t(nc / 16) * PS + nc % 16; };
  auto one = [&](int nc) {
    simd::vf<A> acc[R][1];
    tile<A, R, 1, K, KS, PS, kPanels>(a, col(nc), acc);
    finish<A, L, R, 1>(acc, nc, g.w.bias, e, y, g.ldy, gate, act);
  };
  int nc = n0;
  // Panels: whole blocks start at a panel (their vectors' offsets are then
  // constants), single vectors up to there (AVX2's second half of a panel).
  if constexpr (kPanels)
    for (; nc < n1 && nc % 16 != 0; nc += W) one(nc);
  for (; nc + L::NV * W <= n1; nc += L::NV * W) {
    simd::vf<A> acc[R][L::NV];
    tile<A, R, L::NV, K, KS, PS, kPanels>(a, col(nc), acc);
    finish<A, L, R, L::NV>(acc, nc, g.w.bias, e, y, g.ldy, gate, act);
  }
  for (; nc < n1; nc += W) one(nc);
}

// The A tile of rows [r0, r0 + R): normalised (and modulated) into `tile`,
// copied there when the rows' stride is not K, else x itself.
template <class A, class L, int R>
DFP_INLINE const float* a_side(const LinearArgs& g, int r0, float* tile) {
  constexpr int K = L::K;
  const float* x = g.x + std::size_t(r0) * g.ldx;
  if constexpr (L::a_side == ASide::layernorm) {
    const RowNorm& nm = *g.norm;
    for (int i = 0; i < R;) {
      // Rows sharing a table row take the group of four when they can; the
      // bits of a row do not depend on the group (f32-layernorm.h).
      const float* sh = nullptr;
      int same = 1;
      if (nm.table) {
        const int t = nm.rowt[r0 + i];
        while (i + same < R && same < 4 && nm.rowt[r0 + i + same] == t) ++same;
        sh = nm.table + std::size_t(t) * nm.table_ld + nm.shift;
      } else {
        same = R - i < 4 ? R - i : 4;
      }
      const float* xi = x + std::size_t(i) * g.ldx;
      float* ti = tile + i * K;
      // A table_affine row is the LayerNorm's gamma and beta (no "1 +").
      const bool affine = sh && nm.table_affine;
      const float* gamma = affine ? sh : nm.gamma;
      const float* beta = affine ? sh + K : nm.beta;
      const float* shift = affine ? nullptr : sh;
      const float* scale = sh && !affine ? sh + K : nullptr;
      if (same == 4) {
        layernorm_detail::rows<A, 4>(K, xi, g.ldx, gamma, beta, 1e-5f, shift, scale, 0, ti, K);
      } else {
        same = 1;
        layernorm_detail::rows<A, 1>(K, xi, g.ldx, gamma, beta, 1e-5f, shift, scale, 0, ti, K);
      }
      i += same;
    }
    return tile;
  } else {
    if (g.ldx == K) return x;
    for (int i = 0; i < R; ++i)
      for (int k = 0; k < K; ++k) tile[i * K + k] = x[std::size_t(i) * g.ldx + k];
    return tile;
  }
}

template <class A, class L, int R>
DFP_INLINE void row_tile(const LinearArgs& g, int r0, float* tile) {
  const float* a = a_side<A, L, R>(g, r0, tile);
  for (int r = 0; r < g.ranges; ++r) rows<A, L, R>(a, g, r0, g.n0 + r * g.range_stride, g.n1 + r * g.range_stride);
}

// The last m % MR rows (m known only at run time).
template <class A, class L, int R>
DFP_INLINE void row_tail(int r, const LinearArgs& g, int r0, float* tile) {
  if constexpr (R >= 1) {
    if (r == R) {
      row_tile<A, L, R>(g, r0, tile);
    } else {
      row_tail<A, L, R - 1>(r, g, r0, tile);
    }
  }
}

}  // namespace linear_detail

// Rows [0, L::M) (or [0, g.m) when L::M is 0), the column ranges of g.
template <class A, class L>
void linear(const LinearArgs& g) {
  using namespace linear_detail;
  if constexpr (L::bf16) {
    linear_bf16<A, L>(g);
  } else {
    constexpr int MR = L::MR;
    const int m = L::M ? L::M : g.m;
    alignas(64) float tile[MR * L::K];
    int r0 = 0;
    for (; r0 + MR <= m; r0 += MR) row_tile<A, L, MR>(g, r0, tile);
    if constexpr (L::M) {
      constexpr int rest = L::M % MR;
      if constexpr (rest) row_tile<A, L, rest>(g, r0, tile);
    } else {
      if (r0 < m) row_tail<A, L, MR - 1>(m - r0, g, r0, tile);
    }
  }
}

}  // namespace dfp::kernels::fixed
