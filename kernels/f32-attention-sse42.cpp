// f32_attention__sse42: kernels/f32-attention.h instantiated for SSE4.2 (no FMA: fma is mul + add).
// This unit alone is compiled with -msse4.2 (kernels/CMakeLists.txt).
#include "kernels/f32-attention.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_ATTENTION_INSTANCE(arch_sse42);

void f32_attention__sse42(int lq, int lk, int heads, int dh, float scale, const float* q, int ldq, const float* k,
                         int ldk, const float* v, int ldv, const std::uint8_t* key_mask, float* o, int ldo, int h0,
                         int h1, float* scratch) {
  f32_attention{}(arch_sse42{}, lq, lk, heads, dh, scale, q, ldq, k, ldk, v, ldv, key_mask, o, ldo, h0, h1, scratch);
}

}  // namespace dfp::kernels
