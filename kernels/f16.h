// fp16 GEMM inputs (docs/precision.md): IEEE binary16 weights and
// activations rounded to binary16 at the GEMM input, products summed in fp32
// (a product of two fp16 values is exact in fp32), the fp32 GEMM's epilogues.
// Two ways to run it, chosen at run time, never silently:
//
//   fmlal     aarch64 with FEAT_FHM (HWCAP_ASIMDFHM) and the neon path
//             active: the weights as fp16 in pack_linear's panels
//             (pack_linear_f16), the rows of x rounded to fp16, FMLAL/FMLAL2
//             (vfmlalq_*_f16) add each exact product to an fp32 accumulator,
//             k in order from 0 (kernels/f16-gemm-fmlal.cpp). Not FMLA on
//             half vectors: that would sum in fp16.
//   emulated  any CPU: the weights' fp16 values widened to fp32 panels, the
//             rows of x rounded to fp16 values into a stack tile, then the
//             fp32 gemm of the active ISA path.
//
// Both sum the exact products k = 0..K-1 in order from 0 with one fp32
// rounding per step, so both give the bits of ref::linear_f16
// (kernels/reference.h). A PackedLinear with `f16_input` set takes one of
// them in kernels::gemm: `wt_f16` set means the fmlal panels, `wt` the
// emulated fp32 panels. A planner refuses the emulated one unless asked
// (include/dfp/planner.h, PlannerOptions::fp16_emulation).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "kernels/kernels.h"

namespace dfp::kernels {

// The largest finite fp16 value.
inline constexpr float kF16Max = 65504.0f;

// fp32 -> fp16, IEEE round to nearest even with fp16 subnormals (as the
// FCVT of an Arm CPU with FPCR.FZ16 = 0, or F16C's VCVTPS2PH with imm 0,
// do): a value of magnitude 65520 or more becomes inf, one below 2^-25 a
// signed zero, a NaN a quiet NaN.
inline std::uint16_t f16_from_float(float f) {
  std::uint32_t b;
  std::memcpy(&b, &f, 4);
  const std::uint32_t sign = (b >> 16) & 0x8000u, a = b & 0x7fffffffu;
  if (a > 0x7f800000u) return std::uint16_t(sign | 0x7e00u | ((a >> 13) & 0x3ffu));  // NaN
  if (a >= 0x477ff000u) return std::uint16_t(sign | 0x7c00u);                      // >= 65520: inf
  if (a >= 0x38800000u) {                                                           // >= 2^-14: normal
    std::uint32_t r = a - 0x38000000u;                                               // exponent bias 127 -> 15
    r += 0x0fffu + ((r >> 13) & 1u);
    return std::uint16_t(sign | (r >> 13));
  }
  const int e = int(a >> 23);
  if (e < 102) return std::uint16_t(sign);  // below 2^-25
  // Subnormal: the value in units of 2^-24, rounded to nearest even.
  const std::uint32_t m = (a & 0x7fffffu) | 0x800000u;
  const int shift = 126 - e;  // 14 .. 24
  std::uint32_t q = m >> shift;
  const std::uint32_t rem = m & ((1u << shift) - 1u), half = 1u << (shift - 1);
  if (rem > half || (rem == half && (q & 1u))) ++q;
  return std::uint16_t(sign | q);
}
inline float f16_to_float(std::uint16_t h) {
  const std::uint32_t sign = std::uint32_t(h & 0x8000u) << 16, e = (h >> 10) & 0x1fu, m = h & 0x3ffu;
  std::uint32_t b;
  if (e == 0x1f) {
    b = sign | 0x7f800000u | (m << 13);
  } else if (e != 0) {
    b = sign | ((e + 112u) << 23) | (m << 13);
  } else if (m == 0) {
    b = sign;
  } else {  // subnormal: m 2^-24, normalised
    int s = 0;
    std::uint32_t mm = m;
    while (!(mm & 0x400u)) mm <<= 1, ++s;
    b = sign | (std::uint32_t(113 - s) << 23) | ((mm & 0x3ffu) << 13);
  }
  float f;
  std::memcpy(&f, &b, 4);
  return f;
}
// f rounded to the nearest fp16 value, as a float.
inline float f16_round(float f) { return f16_to_float(f16_from_float(f)); }

// W [N][K] fp16 (PyTorch layout) -> pack_linear's panels [packed_ld(N) /
// 16][K][16] of the fp16 values (the fmlal kernel's weights); `out` holds
// packed_size(N, K) values.
void pack_linear_f16(const std::uint16_t* w, int n, int k, std::uint16_t* out);
// W [N][K] fp16 -> pack_linear's fp32 panels of the same values (the
// emulated path's weights). `out` holds packed_size(N, K) floats.
void pack_linear_f16_as_f32(const std::uint16_t* w, int n, int k, float* out);

enum class F16Path : int { emulated = 0, fmlal = 1 };
const char* f16_path_name(F16Path p);  // "emulated", "fmlal"
// The CPU runs FMLAL/FMLAL2 (aarch64, HWCAP_ASIMDFHM), whatever the active path.
bool cpu_has_fhm();
// The path an fp16 model loaded now is bound for: fmlal when the CPU has
// FEAT_FHM and the active ISA path is neon, else emulated; force_f16_path()
// or DFP_FP16=emulate (at first use) override it. Forcing fmlal where the
// CPU lacks it throws std::invalid_argument naming it.
F16Path f16_path();
void force_f16_path(F16Path p);
void clear_forced_f16_path();
// fp16 GEMM calls served by each path since start-up.
std::uint64_t f16_calls(F16Path p);

// The fmlal kernel (aarch64 builds; calling it where cpu_has_fhm() is false
// is undefined). Same meaning as gemm(); w.wt_f16 in pack_linear_f16's panels.
void f16_gemm__fmlal(int m, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y, int ldy,
                     int n0, int n1);

}  // namespace dfp::kernels
