// f32_fma_peak__sse42: bench/kernels/f32-fma-peak.h for the sse42 path.
#include "f32-fma-peak.h"

namespace dfp::kernels::bench {

template float f32_fma_peak::operator()<arch_sse42>(arch_sse42, std::int64_t) const;

int f32_fma_peak_lanes__sse42() { return kAcc<arch_sse42> * simd::width<arch_sse42>; }
float f32_fma_peak__sse42(std::int64_t iters) { return f32_fma_peak{}(arch_sse42{}, iters); }

}  // namespace dfp::kernels::bench
