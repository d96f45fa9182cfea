// f32_layernorm__neon: kernels/f32-layernorm.h instantiated for NEON (xsimd neon64: Armv8-A
// Advanced SIMD, 32 registers of 4 floats, vector FMA).
// Baseline flags: every AArch64 CPU has it (kernels/isa.inc).
#include "kernels/f32-layernorm.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_LAYERNORM_INSTANCE(arch_neon);

void f32_layernorm__neon(int m, int n, const float* x, int ldx, const float* gamma, const float* beta, float eps,
                         const float* shift, const float* scale, int ldm, float* y, int ldy) {
  f32_layernorm{}(arch_neon{}, m, n, x, ldx, gamma, beta, eps, shift, scale, ldm, y, ldy);
}

}  // namespace dfp::kernels
