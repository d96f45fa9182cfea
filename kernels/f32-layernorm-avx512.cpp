// f32_layernorm__avx512: kernels/f32-layernorm.h instantiated for AVX-512 F/BW/DQ/VL + FMA.
// This unit alone is compiled with -mavx512f -mavx512bw -mavx512dq -mavx512vl -mfma (kernels/CMakeLists.txt).
#include "kernels/f32-layernorm.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_LAYERNORM_INSTANCE(arch_avx512);

void f32_layernorm__avx512(int m, int n, const float* x, int ldx, const float* gamma, const float* beta, float eps,
                         const float* shift, const float* scale, int ldm, float* y, int ldy) {
  f32_layernorm{}(arch_avx512{}, m, n, x, ldx, gamma, beta, eps, shift, scale, ldm, y, ldy);
}

}  // namespace dfp::kernels
