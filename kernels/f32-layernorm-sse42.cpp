// f32_layernorm__sse42: kernels/f32-layernorm.h instantiated for SSE4.2 (no FMA: fma is mul + add).
// This unit alone is compiled with -msse4.2 (kernels/CMakeLists.txt).
#include "kernels/f32-layernorm.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_LAYERNORM_INSTANCE(arch_sse42);

void f32_layernorm__sse42(int m, int n, const float* x, int ldx, const float* gamma, const float* beta, float eps,
                         const float* shift, const float* scale, int ldm, float* y, int ldy) {
  f32_layernorm{}(arch_sse42{}, m, n, x, ldx, gamma, beta, eps, shift, scale, ldm, y, ldy);
}

}  // namespace dfp::kernels
