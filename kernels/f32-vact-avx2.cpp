// f32_vact__avx2: kernels/f32-vact.h instantiated for AVX2 + FMA3.
// This unit alone is compiled with -mavx2 -mfma (kernels/CMakeLists.txt).
#include "kernels/f32-vact.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_VACT_INSTANCE(arch_avx2);

void f32_vact__avx2(Act act, int n, float* x) {
  f32_vact{}(arch_avx2{}, act, n, x);
}

}  // namespace dfp::kernels
