// f32_layernorm__scalar: the portable LayerNorm path, float arithmetic.
// Two passes left to right: mean = sum(x) / n, var = sum((x - mean)^2) / n,
// then y = (x - mean) * rstd * gamma + beta, y = y * (1 + scale) + shift.
#include <cmath>
#include <cstddef>

#include "kernels/kernel-table.h"

namespace dfp::kernels {

void f32_layernorm__scalar(int m, int n, const float* x, int ldx, const float* gamma, const float* beta, float eps,
                           const float* shift, const float* scale, int ldm, float* y, int ldy) {
  if (n <= 0) return;
  for (int r = 0; r < m; ++r) {
    const float* xr = x + std::size_t(r) * ldx;
    float* yr = y + std::size_t(r) * ldy;
    float s = 0.0f;
    for (int j = 0; j < n; ++j) s += xr[j];
    const float mean = s / float(n);
    float q = 0.0f;
    for (int j = 0; j < n; ++j) {
      const float d = xr[j] - mean;
      q += d * d;
    }
    const float rstd = 1.0f / std::sqrt(q / float(n) + eps);
    const float* sh = shift ? shift + std::size_t(r) * ldm : nullptr;
    const float* sc = scale ? scale + std::size_t(r) * ldm : nullptr;
    for (int j = 0; j < n; ++j) {
      float v = (xr[j] - mean) * rstd;
      if (gamma) v *= gamma[j];
      if (beta) v += beta[j];
      if (sc) v *= 1.0f + sc[j];
      if (sh) v += sh[j];
      yr[j] = v;
    }
  }
}

}  // namespace dfp::kernels
