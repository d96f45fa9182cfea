// The driver the aarch64 reduced-precision GEMMs share (kernels/bf16-gemm-bfdot.cpp,
// kernels/f16-gemm-fmlal.cpp); only those two units include it, each with
// its own -march extension.
//
// Shape: row tiles of up to 4 rows; per 16-column panel of the weights, a
// 4 x 4 tile of fp32x4 accumulators (16 of the 32 vector registers; a row's
// rounded inputs and the panel's weight vectors take 8 more), filled by the
// kernel's Sums<MR>(x, ldx, w, panel, acc) over all of K; then each of the
// panel's four 4-column vectors that meets [n0, n1) goes through the neon
// path's fp32 epilogue (f32_gemm_epilogue__neon) with only its lanes inside
// [n0, n1) stored. The padding columns of a panel are zero weights, so the
// whole panel is always summed. Each output value is the same sequence of
// operations wherever it falls, so results do not depend on n0/n1 or on
// how rows are tiled.
#pragma once

#include <arm_neon.h>

#include <algorithm>
#include <cstddef>

#include "kernels/kernel-table.h"

namespace dfp::kernels::arm_reduced {

constexpr int kMaxRows = 4;
// Inputs rounded per chunk of k into a stack tile of kChunk values a row.
constexpr int kChunk = 256;

template <class Sums, int MR>
void rows(const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y, int ldy, int n0, int n1,
          const float* gate) {
  for (int p = n0 / 16; p * 16 < n1; ++p) {
    float32x4_t acc[MR][4];
    Sums::template run<MR>(x, ldx, w, p, acc);
    alignas(16) float t[4][MR][4];
    for (int i = 0; i < MR; ++i)
      for (int j = 0; j < 4; ++j) vst1q_f32(t[j][i], acc[i][j]);
    for (int j = 0; j < 4; ++j) {
      const int c = 16 * p + 4 * j, lo = std::max(n0 - c, 0), hi = std::min(n1 - c, 4);
      if (lo < hi) f32_gemm_epilogue__neon(MR, 1, lo, hi, &t[j][0][0], c, w.bias, e, y, ldy, gate);
    }
  }
}

template <class Sums>
void gemm(int m, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y, int ldy, int n0,
          int n1) {
  if (m <= 0 || n0 >= n1) return;
  const bool gated = e.accumulate && e.gate;
  Epilogue ei = e;  // row_bias moved to the row tile's first row
  for (int i = 0; i < m; i += kMaxRows) {
    const int r = std::min(kMaxRows, m - i);
    if (e.row_bias) ei.row_bias = e.row_bias + i;
    const float* xi = x + std::size_t(i) * ldx;
    float* yi = y + std::size_t(i) * ldy;
    const float* gi = gated ? e.gate + std::size_t(i) * e.ldg : nullptr;
    switch (r) {
      case 4: rows<Sums, 4>(xi, ldx, w, ei, yi, ldy, n0, n1, gi); break;
      case 3: rows<Sums, 3>(xi, ldx, w, ei, yi, ldy, n0, n1, gi); break;
      case 2: rows<Sums, 2>(xi, ldx, w, ei, yi, ldy, n0, n1, gi); break;
      default: rows<Sums, 1>(xi, ldx, w, ei, yi, ldy, n0, n1, gi); break;
    }
  }
}

}  // namespace dfp::kernels::arm_reduced
