// f32_gemm__scalar: the portable GEMM path. Plain C++ in float: a 4 x 16
// tile of accumulators (the compiler may vectorise along n, never along k),
// k = 0..K-1 in order from 0 with a multiply and an add per k, then bias,
// row bias, act, gate/accumulate. The ragged-edge tiles run the same per-element
// arithmetic, so any [n0, n1) split gives the same bits.
#include <cstddef>

#include "kernels/kernel-table.h"
#include "kernels/scalar.h"

namespace dfp::kernels {
namespace {

constexpr int kRows = 4;
constexpr int kCols = 16;

// rows x cols accumulators at (row 0, column nc); R/C > 0 fix the extents at
// compile time for the interior tiles.
template <int R, int C>
void tile(int rows, int cols, int nc, const float* x, int ldx, const PackedLinear& w, const Epilogue& e,
          float* y, int ldy, const float* gate) {
  if constexpr (R > 0) rows = R;
  if constexpr (C > 0) cols = C;
  float acc[kRows][kCols] = {};
  // Column nc + j of row k is at wt[(nc + j) / 16 * pstride + k * ldw + (nc + j) % 16]:
  // contiguous from column nc while the tile stays inside one 16-column panel.
  if (nc % 16 + cols <= 16) {
    const float* wk = w.wt + std::size_t(nc / 16) * w.pstride + nc % 16;
    for (int k = 0; k < w.k; ++k, wk += w.ldw) {
      for (int i = 0; i < rows; ++i) {
        const float xv = x[std::size_t(i) * ldx + k];
        for (int j = 0; j < cols; ++j) acc[i][j] += xv * wk[j];
      }
    }
  } else {
    std::size_t col[kCols];
    for (int j = 0; j < cols; ++j) col[j] = std::size_t((nc + j) / 16) * w.pstride + (nc + j) % 16;
    const float* wk = w.wt;
    for (int k = 0; k < w.k; ++k, wk += w.ldw) {
      for (int i = 0; i < rows; ++i) {
        const float xv = x[std::size_t(i) * ldx + k];
        for (int j = 0; j < cols; ++j) acc[i][j] += xv * wk[col[j]];
      }
    }
  }
  for (int i = 0; i < rows; ++i) {
    float* yr = y + std::size_t(i) * ldy + nc;
    for (int j = 0; j < cols; ++j) {
      float v = acc[i][j];
      if (w.bias) v += w.bias[nc + j];
      if (e.row_bias) v += e.row_bias[i];
      v = scalar::activate(e.act, v);
      if (e.accumulate) v = gate ? yr[j] + gate[std::size_t(i) * e.ldg + nc + j] * v : yr[j] + v;
      yr[j] = v;
    }
  }
}

}  // namespace

void f32_gemm__scalar(int m, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y, int ldy,
                      int n0, int n1) {
  if (m <= 0 || n0 >= n1) return;
  Epilogue ei = e;  // row_bias moved to the row tile's first row
  for (int i = 0; i < m; i += kRows) {
    if (e.row_bias) ei.row_bias = e.row_bias + i;
    const int rows = m - i < kRows ? m - i : kRows;
    const float* xi = x + std::size_t(i) * ldx;
    float* yi = y + std::size_t(i) * ldy;
    const float* gi = e.accumulate && e.gate ? e.gate + std::size_t(i) * e.ldg : nullptr;
    for (int nc = n0; nc < n1; nc += kCols) {
      const int cols = n1 - nc < kCols ? n1 - nc : kCols;
      if (rows == kRows && cols == kCols) {
        tile<kRows, kCols>(rows, cols, nc, xi, ldx, w, ei, yi, ldy, gi);
      } else {
        tile<0, 0>(rows, cols, nc, xi, ldx, w, ei, yi, ldy, gi);
      }
    }
  }
}

}  // namespace dfp::kernels
