// The fp32 FMA-peak probe of every ISA path this build compiles: one unit
// bench/kernels/f32-fma-peak-<id>.cpp per xsimd path of kernels/isa.inc, built
// with the path's flags (dfp_add_fma_peak_probes in bench/kernels/CMakeLists.txt).
// bench_kernels and bench_plan read kernel and planner rates against it.
#pragma once

#include <cstdint>

#include "kernels/kernels.h"

namespace dfp::kernels::bench {

struct FmaPeakProbe {
  float (*run)(std::int64_t iters) = nullptr;  // returns a checksum; FLOPs = 2 * iters * lanes
  int lanes = 0;
};

// The probe of `isa`; {} (run == nullptr) for a path without one here: the
// scalar path, or one of another CPU family. The caller checks isa_supported().
FmaPeakProbe fma_peak_probe(Isa isa);

}  // namespace dfp::kernels::bench
