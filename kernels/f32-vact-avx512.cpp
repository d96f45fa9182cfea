// f32_vact__avx512: kernels/f32-vact.h instantiated for AVX-512 F/BW/DQ/VL + FMA.
// This unit alone is compiled with -mavx512f -mavx512bw -mavx512dq -mavx512vl -mfma (kernels/CMakeLists.txt).
#include "kernels/f32-vact.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_VACT_INSTANCE(arch_avx512);

void f32_vact__avx512(Act act, int n, float* x) {
  f32_vact{}(arch_avx512{}, act, n, x);
}

}  // namespace dfp::kernels
