// f32_vexp__avx2: kernels/f32-vexp.h instantiated for AVX2 + FMA3.
// This unit alone is compiled with -mavx2 -mfma (kernels/CMakeLists.txt).
#include "kernels/f32-vexp.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_VEXP_INSTANCE(arch_avx2);

void f32_vexp__avx2(int n, const float* x, float* y) {
  f32_vexp{}(arch_avx2{}, n, x, y);
}

}  // namespace dfp::kernels
