// f32_gemm__sse42: kernels/f32-gemm.h instantiated for SSE4.2 (no FMA: fma is mul + add).
// This unit alone is compiled with -msse4.2 (kernels/CMakeLists.txt).
#include "kernels/f32-gemm.h"
#include "kernels/kernel-table.h"

namespace dfp::kernels {

template DFP_F32_GEMM_INSTANCE(arch_sse42);

void f32_gemm__sse42(int m, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y, int ldy,
                    int n0, int n1) {
  f32_gemm{}(arch_sse42{}, m, x, ldx, w, e, y, ldy, n0, n1);
}

}  // namespace dfp::kernels
