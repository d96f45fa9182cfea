// f32_softmax__sse42: kernels/f32-softmax.h instantiated for SSE4.2 (no FMA: fma is mul + add).
// This unit alone is compiled with -msse4.2 (kernels/CMakeLists.txt).
#include "kernels/f32-softmax.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_SOFTMAX_INSTANCE(arch_sse42);

void f32_softmax__sse42(int n, float* x) {
  f32_softmax{}(arch_sse42{}, n, x);
}

}  // namespace dfp::kernels
