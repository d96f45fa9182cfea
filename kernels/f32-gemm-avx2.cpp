// f32_gemm__avx2: kernels/f32-gemm.h instantiated for AVX2 + FMA3.
// This unit alone is compiled with -mavx2 -mfma (kernels/CMakeLists.txt).
#include "kernels/f32-gemm.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_GEMM_INSTANCE(arch_avx2);

void f32_gemm__avx2(int m, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y, int ldy,
                    int n0, int n1) {
  f32_gemm{}(arch_avx2{}, m, x, ldx, w, e, y, ldy, n0, n1);
}

}  // namespace dfp::kernels
