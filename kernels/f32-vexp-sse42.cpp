// f32_vexp__sse42: kernels/f32-vexp.h instantiated for SSE4.2 (no FMA: fma is mul + add).
// This unit alone is compiled with -msse4.2 (kernels/CMakeLists.txt).
#include "kernels/f32-vexp.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_VEXP_INSTANCE(arch_sse42);

void f32_vexp__sse42(int n, const float* x, float* y) {
  f32_vexp{}(arch_sse42{}, n, x, y);
}

}  // namespace dfp::kernels
