// f32_softmax__scalar: the portable in-place softmax: max, exp(x - max) and
// its sum left to right, then x *= 1 / sum.
#include <cmath>

#include "kernels/kernel-table.h"

namespace dfp::kernels {

void f32_softmax__scalar(int n, float* x) {
  if (n <= 0) return;
  float mx = x[0];
  for (int i = 1; i < n; ++i) mx = x[i] > mx ? x[i] : mx;
  float sum = 0.0f;
  for (int i = 0; i < n; ++i) {
    x[i] = std::exp(x[i] - mx);
    sum += x[i];
  }
  const float inv = 1.0f / sum;
  for (int i = 0; i < n; ++i) x[i] *= inv;
}

}  // namespace dfp::kernels
