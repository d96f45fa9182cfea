// fp32 peak probe of one xsimd architecture: kAcc independent chains of
// acc = acc * m + a (one fma each where the ISA has FMA, mul + add on
// SSE4.2), enough of them to cover the fma latency times the number of fma
// pipes. Instantiated in bench/kernels/f32-fma-peak-<isa>.cpp.
#pragma once

#include <cstdint>

#include "kernels/simd.h"

namespace dfp::kernels::bench {

struct f32_fma_peak {
  // Runs `iters` rounds; returns a checksum. FLOPs = 2 * iters * lanes().
  template <class Arch>
  float operator()(Arch, std::int64_t iters) const;
};

template <class A>
inline constexpr int kAcc = simd::width<A> >= 16 ? 24 : 12;  // of 32 zmm / 16 ymm, xmm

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
