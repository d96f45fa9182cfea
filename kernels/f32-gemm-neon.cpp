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

namespace dfp::kernels {

// The epilogue of kernels/f32-gemm.h, out of line for the bf16 and fp16
// kernels (kernels/bf16-gemm-bfdot.cpp, kernels/f16-gemm-fmlal.cpp): their
// sums get the neon path's own bias, activation and store code.
void f32_gemm_epilogue__neon(int rows, int nvec, int lo, int hi, const float* t, int nc, const float* bias,
                             const Epilogue& e, float* y, int ldy, const float* gate) {
  gemm_detail::epilogue<arch_neon>(rows, nvec, lo, hi, t, nc, bias, e, y, ldy, gate);
}

}  // namespace dfp::kernels
