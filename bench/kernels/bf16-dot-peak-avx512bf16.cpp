// bf16_dot_peak__avx512bf16: the VDPBF16PS peak probe (bench/kernels/fma-peak-probes.h),
// beside the fp32 FMA probes: kAcc independent chains of acc += a . b over
// bf16 pairs (one VDPBF16PS each: 16 lanes x 2 products x 2 FLOPs), enough
// of them to cover its latency on two pipes (issue 26: 24 chains reach 2.0x
// the fp32 FMA rate on this Zen 5-class host, 12 only 1.84x). x86 only, built
// with the avx512 path's flags and -mavx512bf16 (kernels/CMakeLists.txt,
// dfp_add_fma_peak_probes); run only where cpuid reports AVX512-BF16.
#include <immintrin.h>

#include <cstdint>

namespace dfp::kernels::bench {

namespace {
constexpr int kAcc = 24;
}

// FLOPs of one round = 2 * lanes: kAcc x 16 lanes x 2 products.
int bf16_dot_peak_lanes__avx512bf16() { return kAcc * 16 * 2; }

float bf16_dot_peak__avx512bf16(std::int64_t iters) {
  __m512 acc[kAcc];
#pragma GCC unroll 32
  for (int i = 0; i < kAcc; ++i) acc[i] = _mm512_set1_ps(float(i));
  // Each round adds 2 x 2^-10 x 2^-10 to every lane: no overflow, no denormals.
  const __m512 h = _mm512_set1_ps(0x1p-10f);
  const __m512bh a = _mm512_cvtne2ps_pbh(h, h);
  for (std::int64_t it = 0; it < iters; ++it) {
#pragma GCC unroll 32
    for (int i = 0; i < kAcc; ++i) acc[i] = _mm512_dpbf16_ps(acc[i], a, a);
  }
  __m512 s = _mm512_setzero_ps();
#pragma GCC unroll 32
  for (int i = 0; i < kAcc; ++i) s = _mm512_add_ps(s, acc[i]);
  alignas(64) float lanes[16];
  _mm512_store_ps(lanes, s);
  float sum = 0;
  for (float v : lanes) sum += v;
  return sum;
}

}  // namespace dfp::kernels::bench
