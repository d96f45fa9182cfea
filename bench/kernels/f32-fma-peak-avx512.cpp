// f32_fma_peak__avx512: bench/kernels/f32-fma-peak.h for the avx512 path.
#include "f32-fma-peak.h"

namespace dfp::kernels::bench {

template float f32_fma_peak::operator()<arch_avx512>(arch_avx512, std::int64_t) const;

int f32_fma_peak_lanes__avx512() { return kAcc<arch_avx512> * simd::width<arch_avx512>; }
float f32_fma_peak__avx512(std::int64_t iters) { return f32_fma_peak{}(arch_avx512{}, iters); }

}  // namespace dfp::kernels::bench
