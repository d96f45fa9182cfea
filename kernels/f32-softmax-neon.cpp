// f32_softmax__neon: kernels/f32-softmax.h instantiated for NEON (xsimd neon64: Armv8-A
// Advanced SIMD, 32 registers of 4 floats, vector FMA).
// Baseline flags: every AArch64 CPU has it (kernels/isa.inc).
#include "kernels/f32-softmax.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_SOFTMAX_INSTANCE(arch_neon);

void f32_softmax__neon(int n, float* x) {
  f32_softmax{}(arch_neon{}, n, x);
}

}  // namespace dfp::kernels
