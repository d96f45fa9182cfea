// fp32 peak probe of one xsimd architecture: kAcc independent chains of
// acc = acc * m + a (one fma each where the ISA has FMA, mul + add on
// SSE4.2), enough of them to cover the fma latency times the number of fma
// pipes. Instantiated in bench/kernels/f32-fma-peak-<isa>.cpp; found by Isa
// through bench/kernels/fma-peak-probes.h.
#pragma once

#include <cstdint>
#include <type_traits>

#include "kernels/simd.h"

namespace dfp::kernels::bench {

struct f32_fma_peak {
  // Runs `iters` rounds; returns a checksum. FLOPs = 2 * iters * lanes().
  template <class Arch>
  float operator()(Arch, std::int64_t iters) const;
};

// Chains in flight: fma latency x fma pipes of the cores the path runs on
// (up to 2 x 4 on AVX-512 and AVX2 cores; up to 4 x 4 on Neoverse V1, 2 x 7 on
// Cortex-A72 for NEON), within the registers: 24 of the 32 zmm or NEON v
// registers, 12 of the 16 ymm or xmm.
template <class A>
inline constexpr int kAcc = simd::width<A> >= 16 || std::is_base_of_v<xsimd::neon64, A> ? 24 : 12;

template <class A>
float f32_fma_peak::operator()(A, std::int64_t iters) const {
  using V = simd::vf<A>;
  V acc[kAcc<A>];
#pragma GCC unroll 32
  for (int i = 0; i < kAcc<A>; ++i) acc[i] = V(1.0f + 0.01f * float(i));
  // acc -> acc * 0.999999 + 1e-6 converges to 1: no overflow, no denormals.
  const V m(0.999999f), a(1e-6f);
  for (std::int64_t it = 0; it < iters; ++it) {
#pragma GCC unroll 32
    for (int i = 0; i < kAcc<A>; ++i) acc[i] = simd::fmadd<A>(acc[i], m, a);
  }
  V s(0.0f);
#pragma GCC unroll 32
  for (int i = 0; i < kAcc<A>; ++i) s = s + acc[i];
  return simd::hsum<A>(s);
}

}  // namespace dfp::kernels::bench
