// f32_fma_peak__neon: bench/kernels/f32-fma-peak.h for the neon path.
#include "f32-fma-peak.h"

namespace dfp::kernels::bench {

template float f32_fma_peak::operator()<arch_neon>(arch_neon, std::int64_t) const;

int f32_fma_peak_lanes__neon() { return kAcc<arch_neon> * simd::width<arch_neon>; }
float f32_fma_peak__neon(std::int64_t iters) { return f32_fma_peak{}(arch_neon{}, iters); }

}  // namespace dfp::kernels::bench
