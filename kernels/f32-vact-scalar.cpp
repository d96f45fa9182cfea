// f32_vact__scalar: the portable in-place activation (std::erf/tanh/exp in float).
#include "kernels/kernel-table.h"
#include "kernels/scalar.h"

namespace dfp::kernels {

void f32_vact__scalar(Act act, int n, float* x) {
  if (act == Act::none) return;
  for (int i = 0; i < n; ++i) x[i] = scalar::activate(act, x[i]);
}

}  // namespace dfp::kernels
