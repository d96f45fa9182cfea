// bf16_gemm__bfdot: the bf16 GEMM (kernels/bf16.h) with FEAT_BF16's BFDOT
// on aarch64. This unit alone is compiled with +bf16 (kernels/CMakeLists.txt);
// dispatch.cpp calls it only where the kernel reports HWCAP2_BF16.
//
// The weights in pack_linear_bf16's k-pair panels: per pair of k, a panel's
// 16 columns are four 128-bit vectors of 4 columns x 2 k. The rows of x are
// rounded to bf16 pairs (bf16_from_float, round to nearest even, as the
// reference) into a stack tile; per pair, BFDOT by element
// (vbfdotq_laneq_f32) adds both products of a column's pair to its fp32
// lane. BFDOT sums a pair in its own way (Arm's BFDotAdd: no intermediate
// rounding to IEEE, round to odd, denormals flushed without FEAT_EBF16), so
// the sums are within fp32 accumulation error of ref::linear_bf16, not its
// bits; the tests hold it to that (tests/kernels/test_gemm_reduced.cpp).
#include <cstring>

#include "kernels/arm-reduced-gemm.h"
#include "kernels/bf16.h"

namespace dfp::kernels {
namespace {

using arm_reduced::kChunk;

struct BfdotSums {
  template <int MR, int L>
  static inline void step(const std::uint16_t* wq, const bfloat16x8_t (&xv)[MR], float32x4_t (&acc)[MR][4]) {
    bfloat16x8_t wv[4];
    for (int j = 0; j < 4; ++j) wv[j] = vreinterpretq_bf16_u16(vld1q_u16(wq + L * 32 + j * 8));
    for (int i = 0; i < MR; ++i)
      for (int j = 0; j < 4; ++j) acc[i][j] = vbfdotq_laneq_f32(acc[i][j], wv[j], xv[i], L);
  }

  template <int MR>
  static void run(const float* x, int ldx, const PackedLinear& w, int panel, float32x4_t (&acc)[MR][4]) {
    const std::uint16_t* wp = w.wt_bf16 + std::size_t(panel) * kpairs(w.k) * 32;
    for (int i = 0; i < MR; ++i)
      for (int j = 0; j < 4; ++j) acc[i][j] = vdupq_n_f32(0.0f);
    alignas(16) std::uint16_t xb[MR][kChunk];
    for (int k0 = 0; k0 < w.k; k0 += kChunk) {
      const int kk = std::min(kChunk, w.k - k0), np = (kk + 1) / 2;
      for (int i = 0; i < MR; ++i) {
        const float* xr = x + std::size_t(i) * ldx + k0;
        for (int c = 0; c < kk; ++c) xb[i][c] = bf16_from_float(xr[c]);
        for (int c = kk; c < 2 * np; ++c) xb[i][c] = 0;
      }
      const std::uint16_t* wk = wp + std::size_t(k0 / 2) * 32;
      int q = 0;
      for (; q + 4 <= np; q += 4) {
        bfloat16x8_t xv[MR];
        for (int i = 0; i < MR; ++i) xv[i] = vreinterpretq_bf16_u16(vld1q_u16(&xb[i][2 * q]));
        const std::uint16_t* wq = wk + std::size_t(q) * 32;
        step<MR, 0>(wq, xv, acc);
        step<MR, 1>(wq, xv, acc);
        step<MR, 2>(wq, xv, acc);
        step<MR, 3>(wq, xv, acc);
      }
      for (; q < np; ++q) {  // the last pairs: each row's pair broadcast
        bfloat16x8_t wv[4];
        for (int j = 0; j < 4; ++j) wv[j] = vreinterpretq_bf16_u16(vld1q_u16(wk + std::size_t(q) * 32 + j * 8));
        for (int i = 0; i < MR; ++i) {
          std::uint32_t pair;
          std::memcpy(&pair, &xb[i][2 * q], 4);
          const bfloat16x8_t xd = vreinterpretq_bf16_u32(vdupq_n_u32(pair));
          for (int j = 0; j < 4; ++j) acc[i][j] = vbfdotq_f32(acc[i][j], wv[j], xd);
        }
      }
    }
  }
};

}  // namespace

void bf16_gemm__bfdot(int m, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y, int ldy,
                      int n0, int n1) {
  arm_reduced::gemm<BfdotSums>(m, x, ldx, w, e, y, ldy, n0, n1);
}

}  // namespace dfp::kernels
