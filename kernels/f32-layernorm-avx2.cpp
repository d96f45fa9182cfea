// f32_layernorm__avx2: kernels/f32-layernorm.h instantiated for AVX2 + FMA3.
// This unit alone is compiled with -mavx2 -mfma (kernels/CMakeLists.txt).
#include "kernels/f32-layernorm.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_LAYERNORM_INSTANCE(arch_avx2);

void f32_layernorm__avx2(int m, int n, const float* x, int ldx, const float* gamma, const float* beta, float eps,
                         const float* shift, const float* scale, int ldm, float* y, int ldy) {
  f32_layernorm{}(arch_avx2{}, m, n, x, ldx, gamma, beta, eps, shift, scale, ldm, y, ldy);
}

}  // namespace dfp::kernels
