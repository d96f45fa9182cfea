// fma_peak_probe(): the per-path probes by Isa (baseline code, no ISA flags).
#include "bench/kernels/fma-peak-probes.h"

#include "kernels/isa.h"

namespace dfp::kernels::bench {

#define DFP_ISA_PATH(id, name, family, arch, flags, ...) \
  DFP_ISA_SIMD_##family(float f32_fma_peak__##id(std::int64_t iters); int f32_fma_peak_lanes__##id();)
#include "kernels/isa.inc"
#undef DFP_ISA_PATH

FmaPeakProbe fma_peak_probe(Isa isa) {
  switch (isa) {
#define DFP_ISA_PATH(id, name, family, arch, flags, ...) \
  DFP_ISA_SIMD_##family(case Isa::id: return FmaPeakProbe{f32_fma_peak__##id, f32_fma_peak_lanes__##id()};)
#include "kernels/isa.inc"
#undef DFP_ISA_PATH
    default: break;
  }
  return {};
}

}  // namespace dfp::kernels::bench
