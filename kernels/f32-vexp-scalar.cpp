// f32_vexp__scalar: the portable elementwise exp (std::exp in float, libm's
// correctly-rounded-or-nearly expf).
#include <cmath>

#include "kernels/kernel-table.h"

namespace dfp::kernels {

void f32_vexp__scalar(int n, const float* x, float* y) {
  for (int i = 0; i < n; ++i) y[i] = std::exp(x[i]);
}

}  // namespace dfp::kernels
