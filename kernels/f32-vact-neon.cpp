// f32_vact__neon: kernels/f32-vact.h instantiated for NEON (xsimd neon64: Armv8-A
// Advanced SIMD, 32 registers of 4 floats, vector FMA).
// Baseline flags: every AArch64 CPU has it (kernels/isa.inc).
#include "kernels/f32-vact.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_VACT_INSTANCE(arch_neon);

void f32_vact__neon(Act act, int n, float* x) {
  f32_vact{}(arch_neon{}, act, n, x);
}

}  // namespace dfp::kernels
