// f32_vexp__avx512: kernels/f32-vexp.h instantiated for AVX-512 F/BW/DQ/VL + FMA.
// This unit alone is compiled with -mavx512f -mavx512bw -mavx512dq -mavx512vl -mfma (kernels/CMakeLists.txt).
#include "kernels/f32-vexp.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_VEXP_INSTANCE(arch_avx512);

void f32_vexp__avx512(int n, const float* x, float* y) {
  f32_vexp{}(arch_avx512{}, n, x, y);
}

}  // namespace dfp::kernels
