// f32_vact__sse42: kernels/f32-vact.h instantiated for SSE4.2 (no FMA: fma is mul + add).
// This unit alone is compiled with -msse4.2 (kernels/CMakeLists.txt).
#include "kernels/f32-vact.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_VACT_INSTANCE(arch_sse42);

void f32_vact__sse42(Act act, int n, float* x) {
  f32_vact{}(arch_sse42{}, act, n, x);
}

}  // namespace dfp::kernels
