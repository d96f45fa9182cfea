// f32_fma_peak__avx2: bench/kernels/f32-fma-peak.h for the avx2 path.
#include "f32-fma-peak.h"

namespace dfp::kernels::bench {

template float f32_fma_peak::operator()<arch_avx2>(arch_avx2, std::int64_t) const;

int f32_fma_peak_lanes__avx2() { return kAcc<arch_avx2> * simd::width<arch_avx2>; }
float f32_fma_peak__avx2(std::int64_t iters) { return f32_fma_peak{}(arch_avx2{}, iters); }

}  // namespace dfp::kernels::bench
