// f32_gemm__neon: kernels/f32-gemm.h instantiated for NEON (xsimd neon64: Armv8-A
// Advanced SIMD, 32 registers of 4 floats, vector FMA).
// Baseline flags: every AArch64 CPU has it (kernels/isa.inc).
#include "kernels/f32-gemm.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_GEMM_INSTANCE(arch_neon);

void f32_gemm__neon(int m, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y, int ldy,
                    int n0, int n1) {
  f32_gemm{}(arch_neon{}, m, x, ldx, w, e, y, ldy, n0, n1);
}

}  // namespace dfp::kernels
