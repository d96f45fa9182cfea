// The fp32 FMA-peak probe of every ISA path this build compiles: one unit
// bench/kernels/f32-fma-peak-<id>.cpp per xsimd path of kernels/isa.inc, built
// with the path's flags (dfp_add_fma_peak_probes in bench/kernels/CMakeLists.txt).
// bench_kernels, bench_plan and dfp-bench read kernel and planner rates
// against it.
#pragma once

#include <cstdint>
#include <vector>

#include "kernels/kernels.h"

namespace dfp::kernels::bench {

struct FmaPeakProbe {
  float (*run)(std::int64_t iters) = nullptr;  // returns a checksum; FLOPs = 2 * iters * lanes
  int lanes = 0;
};

// The probe of `isa`; {} (run == nullptr) for a path without one here: the
// scalar path, or one of another CPU family. The caller checks isa_supported().
FmaPeakProbe fma_peak_probe(Isa isa);

// The FMA peak of `isa` in GFLOP/s with `threads` threads running its probe
// at once: the best of `reps` wall-clock runs of `iters` iterations per
// thread; iters 0 (the default) sizes the runs to about 3 ms each from a
// short first run (20M iterations on one AVX-512 core; far fewer in a
// sanitizer build, where the probe runs a hundred times slower). 0 when the path has no probe here
// or this CPU does not run it. With `cpus` (a planner's cores(): -1 = not
// pinned), probe thread i runs on cpus[i] as the planner's member i does;
// otherwise the threads inherit the caller's affinity (a caller pinned to
// one CPU would get a one-CPU "2-thread" peak).
double fma_peak_gflops(Isa isa, int threads, const std::vector<int>& cpus = {}, std::int64_t iters = 0,
                       int reps = 5);

// The bf16 dot-product peak (VDPBF16PS, 24 chains; bench/kernels/bf16-dot-peak-avx512bf16.cpp)
// in GFLOP/s, measured as fma_peak_gflops() measures: the peak a bf16 model's
// plan on the avx512bf16 path is read against (dfp-bench's peak_fraction).
// 0 where the build has no probe (not x86) or the CPU has no AVX512-BF16.
FmaPeakProbe bf16_peak_probe();
double bf16_peak_gflops(int threads, const std::vector<int>& cpus = {}, std::int64_t iters = 0, int reps = 5);

}  // namespace dfp::kernels::bench
