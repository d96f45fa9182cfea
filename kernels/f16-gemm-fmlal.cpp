// f16_gemm__fmlal: the fp16 GEMM (kernels/f16.h) with FEAT_FHM's
// FMLAL/FMLAL2 on aarch64. This unit alone is compiled with +fp16fml
// (kernels/CMakeLists.txt); dispatch.cpp calls it only where the kernel
// reports HWCAP_ASIMDFHM.
//
// The weights as fp16 in pack_linear's panels: per k, a panel's 16 columns
// are two 128-bit vectors of 8 fp16. The rows of x are rounded to fp16
// (f16_from_float, round to nearest even, as the reference) into a stack
// tile; per k, FMLAL (low 4 columns) and FMLAL2 (high 4) by element
// (vfmlalq_laneq_{low,high}_f16) add the exact product of a weight and the
// row's value to an fp32 lane with one rounding, k in order from 0: the
// bits of ref::linear_f16. Not FMLA on half vectors, which would sum in fp16.
#include "kernels/arm-reduced-gemm.h"
#include "kernels/f16.h"

namespace dfp::kernels {
namespace {

using arm_reduced::kChunk;

struct FmlalSums {
  template <int MR, int L>
  static inline void step(const std::uint16_t* wr, const float16x8_t (&xv)[MR], float32x4_t (&acc)[MR][4]) {
    const float16x8_t w0 = vreinterpretq_f16_u16(vld1q_u16(wr + L * 16));
    const float16x8_t w1 = vreinterpretq_f16_u16(vld1q_u16(wr + L * 16 + 8));
    for (int i = 0; i < MR; ++i) {
      acc[i][0] = vfmlalq_laneq_low_f16(acc[i][0], w0, xv[i], L);
      acc[i][1] = vfmlalq_laneq_high_f16(acc[i][1], w0, xv[i], L);
      acc[i][2] = vfmlalq_laneq_low_f16(acc[i][2], w1, xv[i], L);
      acc[i][3] = vfmlalq_laneq_high_f16(acc[i][3], w1, xv[i], L);
    }
  }

  template <int MR>
  static void run(const float* x, int ldx, const PackedLinear& w, int panel, float32x4_t (&acc)[MR][4]) {
    const std::uint16_t* wp = w.wt_f16 + std::size_t(panel) * 16 * w.k;
    for (int i = 0; i < MR; ++i)
      for (int j = 0; j < 4; ++j) acc[i][j] = vdupq_n_f32(0.0f);
    alignas(16) std::uint16_t xh[MR][kChunk];
    for (int k0 = 0; k0 < w.k; k0 += kChunk) {
      const int kk = std::min(kChunk, w.k - k0);
      for (int i = 0; i < MR; ++i) {
        const float* xr = x + std::size_t(i) * ldx + k0;
        for (int c = 0; c < kk; ++c) xh[i][c] = f16_from_float(xr[c]);
      }
      const std::uint16_t* wk = wp + std::size_t(k0) * 16;
      int c = 0;
      for (; c + 8 <= kk; c += 8) {
        float16x8_t xv[MR];
        for (int i = 0; i < MR; ++i) xv[i] = vreinterpretq_f16_u16(vld1q_u16(&xh[i][c]));
        const std::uint16_t* wr = wk + std::size_t(c) * 16;
        step<MR, 0>(wr, xv, acc);
        step<MR, 1>(wr, xv, acc);
        step<MR, 2>(wr, xv, acc);
        step<MR, 3>(wr, xv, acc);
        step<MR, 4>(wr, xv, acc);
        step<MR, 5>(wr, xv, acc);
        step<MR, 6>(wr, xv, acc);
        step<MR, 7>(wr, xv, acc);
      }
      for (; c < kk; ++c) {  // the last k: each row's value broadcast
        const std::uint16_t* wr = wk + std::size_t(c) * 16;
        const float16x8_t w0 = vreinterpretq_f16_u16(vld1q_u16(wr)), w1 = vreinterpretq_f16_u16(vld1q_u16(wr + 8));
        for (int i = 0; i < MR; ++i) {
          const float16x8_t xd = vreinterpretq_f16_u16(vdupq_n_u16(xh[i][c]));
          acc[i][0] = vfmlalq_low_f16(acc[i][0], w0, xd);
          acc[i][1] = vfmlalq_high_f16(acc[i][1], w0, xd);
          acc[i][2] = vfmlalq_low_f16(acc[i][2], w1, xd);
          acc[i][3] = vfmlalq_high_f16(acc[i][3], w1, xd);
        }
      }
    }
  }
};

}  // namespace

void f16_gemm__fmlal(int m, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y, int ldy,
                     int n0, int n1) {
  arm_reduced::gemm<FmlalSums>(m, x, ldx, w, e, y, ldy, n0, n1);
}

}  // namespace dfp::kernels
