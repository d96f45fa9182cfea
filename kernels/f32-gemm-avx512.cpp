// f32_gemm__avx512: kernels/f32-gemm.h instantiated for AVX-512 F/BW/DQ/VL + FMA.
// This unit alone is compiled with -mavx512f -mavx512bw -mavx512dq -mavx512vl -mfma (kernels/CMakeLists.txt).
#include "kernels/f32-gemm.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_GEMM_INSTANCE(arch_avx512);

void f32_gemm__avx512(int m, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y, int ldy,
                    int n0, int n1) {
  f32_gemm{}(arch_avx512{}, m, x, ldx, w, e, y, ldy, n0, n1);
}

}  // namespace dfp::kernels

namespace dfp::kernels {

// The epilogue above, out of line for the bf16 kernel
// (kernels/bf16-gemm-avx512bf16.cpp): its sums get the fp32 path's own
// bias, activation and store code, compiled here with this path's flags.
void f32_gemm_epilogue__avx512(int rows, int nvec, int lo, int hi, const float* t, int nc, const float* bias,
                               const Epilogue& e, float* y, int ldy, const float* gate) {
  gemm_detail::epilogue<arch_avx512>(rows, nvec, lo, hi, t, nc, bias, e, y, ldy, gate);
}

}  // namespace dfp::kernels
