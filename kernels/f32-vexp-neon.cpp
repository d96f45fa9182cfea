// f32_vexp__neon: kernels/f32-vexp.h instantiated for NEON (xsimd neon64: Armv8-A
// Advanced SIMD, 32 registers of 4 floats, vector FMA).
// Baseline flags: every AArch64 CPU has it (kernels/isa.inc).
#include "kernels/f32-vexp.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_VEXP_INSTANCE(arch_neon);

void f32_vexp__neon(int n, const float* x, float* y) {
  f32_vexp{}(arch_neon{}, n, x, y);
}

}  // namespace dfp::kernels
