// f32_softmax__avx2: kernels/f32-softmax.h instantiated for AVX2 + FMA3.
// This unit alone is compiled with -mavx2 -mfma (kernels/CMakeLists.txt).
#include "kernels/f32-softmax.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_SOFTMAX_INSTANCE(arch_avx2);

void f32_softmax__avx2(int n, float* x) {
  f32_softmax{}(arch_avx2{}, n, x);
}

}  // namespace dfp::kernels
