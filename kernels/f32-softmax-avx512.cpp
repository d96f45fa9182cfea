// f32_softmax__avx512: kernels/f32-softmax.h instantiated for AVX-512 F/BW/DQ/VL + FMA.
// This unit alone is compiled with -mavx512f -mavx512bw -mavx512dq -mavx512vl -mfma (kernels/CMakeLists.txt).
#include "kernels/f32-softmax.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_SOFTMAX_INSTANCE(arch_avx512);

void f32_softmax__avx512(int n, float* x) {
  f32_softmax{}(arch_avx512{}, n, x);
}

}  // namespace dfp::kernels
