// f32_attention__avx2: kernels/f32-attention.h instantiated for AVX2 + FMA3.
// This unit alone is compiled with -mavx2 -mfma (kernels/CMakeLists.txt).
#include "kernels/f32-attention.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_ATTENTION_INSTANCE(arch_avx2);

void f32_attention__avx2(int lq, int lk, int heads, int dh, float scale, const float* q, int ldq, const float* k,
                         int ldk, const float* v, int ldv, const std::uint8_t* key_mask, float* o, int ldo, int h0,
                         int h1, float* scratch) {
  f32_attention{}(arch_avx2{}, lq, lk, heads, dh, scale, q, ldq, k, ldk, v, ldv, key_mask, o, ldo, h0, h1, scratch);
}

}  // namespace dfp::kernels
