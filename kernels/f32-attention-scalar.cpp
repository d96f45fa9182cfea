// f32_attention__scalar: the portable attention path, float arithmetic:
// scores, max-subtracted softmax over unmasked keys, then PV scaled by
// 1 / sum. A query with every key masked gets 0.
#include <cmath>
#include <cstddef>

#include "kernels/kernel-table.h"

namespace dfp::kernels {

void f32_attention__scalar(int lq, int lk, int heads, int dh, float scale, const float* q, int ldq, const float* k,
                           int ldk, const float* v, int ldv, const std::uint8_t* key_mask, float* o, int ldo, int h0,
                           int h1, float* scratch) {
  (void)heads;
  for (int h = h0; h < h1; ++h) {
    const std::size_t hc = std::size_t(h) * dh;
    for (int i = 0; i < lq; ++i) {
      const float* qi = q + std::size_t(i) * ldq + hc;
      float* oi = o + std::size_t(i) * ldo + hc;
      float mx = -HUGE_VALF;
      bool any = false;
      for (int j = 0; j < lk; ++j) {
        if (key_mask && key_mask[j]) continue;
        const float* kj = k + std::size_t(j) * ldk + hc;
        float s = 0.0f;
        for (int d = 0; d < dh; ++d) s += qi[d] * kj[d];
        s *= scale;
        scratch[j] = s;
        mx = (!any || s > mx) ? s : mx;
        any = true;
      }
      for (int d = 0; d < dh; ++d) oi[d] = 0.0f;
      if (!any) continue;
      float sum = 0.0f;
      for (int j = 0; j < lk; ++j) {
        if (key_mask && key_mask[j]) continue;
        scratch[j] = std::exp(scratch[j] - mx);
        sum += scratch[j];
      }
      for (int j = 0; j < lk; ++j) {
        if (key_mask && key_mask[j]) continue;
        const float* vj = v + std::size_t(j) * ldv + hc;
        const float p = scratch[j];
        for (int d = 0; d < dh; ++d) oi[d] += p * vj[d];
      }
      const float inv = 1.0f / sum;
      for (int d = 0; d < dh; ++d) oi[d] *= inv;
    }
  }
}

}  // namespace dfp::kernels
