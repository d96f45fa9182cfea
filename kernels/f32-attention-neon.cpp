// f32_attention__neon: kernels/f32-attention.h instantiated for NEON (xsimd neon64: Armv8-A
// Advanced SIMD, 32 registers of 4 floats, vector FMA).
// Baseline flags: every AArch64 CPU has it (kernels/isa.inc).
#include "kernels/f32-attention.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_ATTENTION_INSTANCE(arch_neon);

void f32_attention__neon(int lq, int lk, int heads, int dh, float scale, const float* q, int ldq, const float* k,
                         int ldk, const float* v, int ldv, const std::uint8_t* key_mask, float* o, int ldo, int h0,
                         int h1, float* scratch) {
  f32_attention{}(arch_neon{}, lq, lk, heads, dh, scale, q, ldq, k, ldk, v, ldv, key_mask, o, ldo, h0, h1, scratch);
}

}  // namespace dfp::kernels
