// bf16 GEMM inputs (docs/precision.md): bfloat16 weights and activations
// rounded to bfloat16 at the GEMM input, products summed in fp32, the fp32
// GEMM's epilogues. Two ways to run it, chosen at run time, never silently:
//
//   avx512bf16  the CPU has AVX512-BF16 and the active ISA path is avx512:
//               weights in k-pair panels (pack_linear_bf16), VCVTNE2PS2BF16
//               rounds the rows of x, VDPBF16PS accumulates pairs of products
//               (kernels/bf16-gemm-avx512bf16.cpp).
//   emulated    any CPU: the weights' bf16 values widened to fp32 panels
//               (pack_linear's layout), the rows of x rounded to bf16 values
//               into a stack tile, then the fp32 gemm of the active ISA path.
//               A product of two bf16 values is exact in fp32, and the fp32
//               gemm sums k = 0..K-1 in order from 0, so the sums are the
//               bits of ref::linear_bf16 (kernels/reference.h).
//
// A PackedLinear with `bf16_input` set takes one of them in kernels::gemm and
// kernels::linear: `wt_bf16` set means the avx512bf16 panels, `wt` the
// emulated fp32 panels. Which one a model's weights are bound as is decided
// at load (bf16_path()); a planner refuses the emulated one unless asked
// (include/dfp/planner.h, PlannerOptions::bf16_emulation).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "kernels/kernels.h"

namespace dfp::kernels {

// fp32 -> bf16, round to nearest even, as VCVTNE2PS2BF16 does: an fp32
// denormal becomes a signed zero (the instruction treats denormal inputs as
// zero), a NaN stays a quiet NaN, a value past the largest bf16 becomes inf.
inline std::uint16_t bf16_from_float(float f) {
  std::uint32_t b;
  std::memcpy(&b, &f, 4);
  if ((b & 0x7f800000u) == 0x7f800000u && (b & 0x007fffffu) != 0) return std::uint16_t((b >> 16) | 0x0040u);
  if ((b & 0x7f800000u) == 0) return std::uint16_t((b >> 16) & 0x8000u);
  b += 0x7fffu + ((b >> 16) & 1u);
  return std::uint16_t(b >> 16);
}
inline float bf16_to_float(std::uint16_t h) {
  const std::uint32_t b = std::uint32_t(h) << 16;
  float f;
  std::memcpy(&f, &b, 4);
  return f;
}
// f rounded to the nearest bf16 value, as a float.
inline float bf16_round(float f) { return bf16_to_float(bf16_from_float(f)); }

// The k-pair panels of the avx512bf16 kernel: W [N][K] (bf16, PyTorch
// layout) -> [packed_ld(N) / 16][kpairs(K)][16][2], element (k, c) at
// panel c / 16, pair k / 2, lane c % 16, half k % 2; the odd K's last pair
// and the padding columns are zero. `out` holds packed_size_bf16(N, K).
inline int kpairs(int k) { return (k + 1) / 2; }
inline std::size_t packed_size_bf16(int n, int k) { return std::size_t(packed_ld(n)) * 2 * std::size_t(kpairs(k)); }
void pack_linear_bf16(const std::uint16_t* w, int n, int k, std::uint16_t* out);
// W [N][K] bf16 -> pack_linear's fp32 panels of the same values (the
// emulated path's weights). `out` holds packed_size(N, K) floats.
void pack_linear_bf16_as_f32(const std::uint16_t* w, int n, int k, float* out);

// bfdot: aarch64 with FEAT_BF16 (HWCAP2_BF16) and the neon path active: the
// same k-pair panels, BFDOT (kernels/bf16-gemm-bfdot.cpp).
enum class Bf16Path : int { emulated = 0, avx512bf16 = 1, bfdot = 2 };
const char* bf16_path_name(Bf16Path p);  // "emulated", "avx512bf16", "bfdot"
// The CPU runs BFDOT (aarch64, HWCAP2_BF16), whatever the active path.
bool cpu_has_arm_bf16();
// The CPU (and OS) run AVX512-BF16 (cpuid 7.1 EAX bit 5 beside AVX-512 F, BW,
// DQ, VL and the ZMM state), whatever the active path.
bool cpu_has_avx512bf16();
// The path a bf16 model loaded now is bound for: avx512bf16 when the CPU has
// it and the active ISA path is avx512 (DFP_ISA=avx2 makes an AVX-512 machine
// look like an AVX2 one, also here), bfdot when the
// CPU has FEAT_BF16 and the active path is neon, else emulated; force_bf16_path() or
// DFP_BF16=emulate (at first use) override it. Forcing avx512bf16 where the
// CPU lacks it throws std::invalid_argument naming it.
Bf16Path bf16_path();
void force_bf16_path(Bf16Path p);
void clear_forced_bf16_path();
// bf16 GEMM calls served by each path since start-up (the tests' proof of
// the path that ran). An emulated call's inner fp32 gemm counts in
// isa_calls() too.
std::uint64_t bf16_calls(Bf16Path p);

// The avx512bf16 kernel (x86 builds; calling it where cpu_has_avx512bf16()
// is false is undefined). Same meaning as gemm(); w.wt_bf16 in
// pack_linear_bf16's panels.
void bf16_gemm__avx512bf16(int m, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y,
                           int ldy, int n0, int n1);
// The bfdot kernel (aarch64 builds; calling it where cpu_has_arm_bf16() is
// false is undefined). Same meaning as gemm(); w.wt_bf16 in
// pack_linear_bf16's panels.
void bf16_gemm__bfdot(int m, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y, int ldy,
                      int n0, int n1);

}  // namespace dfp::kernels
