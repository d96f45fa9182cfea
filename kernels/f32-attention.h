// Multi-head scaled dot-product attention, f32, for one xsimd architecture.
// Instantiated in the units f32-attention-<isa>.cpp generated from kernels/kernel-unit.cpp.in.
//
// Per head h in [h0, h1) and query i:
//   scores  s_j = scale * (Q_i . K_j), W keys at a time (dot over d in vector
//           lanes, the partial last vector zero-padded, the W keys' lanes
//           reduced together by hsum_rows), then -inf for masked keys;
//   softmax the f32-softmax.h row helpers on scratch[0, lk): max, exp, sum;
//   PV      O_i = (sum_j p_j V_j) * (1 / sum), even and odd j summed apart
//           then added, masked keys skipped, up to 4 vectors of d per pass.
// A query without unmasked keys gets O = 0.
#pragma once

#include "kernels/f32-softmax.h"
#include "kernels/simd.h"

namespace dfp::kernels {

struct f32_attention {
  template <class Arch>
  void operator()(Arch, int lq, int lk, int heads, int dh, float scale, const float* q, int ldq, const float* k,
                  int ldk, const float* v, int ldv, const std::uint8_t* key_mask, float* o, int ldo, int h0, int h1,
                  float* scratch) const;
};

#define DFP_F32_ATTENTION_INSTANCE(A)                                                                          \
  void f32_attention::operator()<A>(A, int lq, int lk, int heads, int dh, float scale, const float* q, int ldq, \
                                    const float* k, int ldk, const float* v, int ldv,                          \
                                    const std::uint8_t* key_mask, float* o, int ldo, int h0, int h1,           \
                                    float* scratch) const

// One instance per xsimd path (kernels/isa.inc), each in its own unit.
#define DFP_ISA_PATH(id, name, family, arch, flags, ...) \
  DFP_ISA_SIMD_##family(extern template DFP_F32_ATTENTION_INSTANCE(arch_##id);)
#include "kernels/isa.inc"
#undef DFP_ISA_PATH

namespace attention_detail {

// s[t] = scale * q . k_t for the keys k_t = k + t * ldk, t in [0, nk), nk <= W:
// one vector of dot-product lanes per key, the W of them reduced together
// by simd::hsum_rows (lane t = key t). Lanes t >= nk repeat key nk - 1 and are
// not stored.
template <class A>
DFP_INLINE void scores(int dh, float scale, const float* q, const float* k, int ldk, int nk, float* s) {
  using V = simd::vf<A>;
  constexpr int W = simd::width<A>;
  const float* kt[W];
#pragma GCC unroll 16
  for (int t = 0; t < W; ++t) kt[t] = k + std::size_t(t < nk ? t : nk - 1) * ldk;
  V acc[W];
#pragma GCC unroll 16
  for (int t = 0; t < W; ++t) acc[t] = V(0.0f);
  int d = 0;
  for (; d + W <= dh; d += W) {
    const V qv = simd::load<A>(q + d);
#pragma GCC unroll 16
    for (int t = 0; t < W; ++t) acc[t] = simd::fmadd<A>(qv, simd::load<A>(kt[t] + d), acc[t]);
  }
  if (d < dh) {
    const V qv = simd::load_lanes<A>(q + d, 0, dh - d, 0.0f);
#pragma GCC unroll 16
    for (int t = 0; t < W; ++t) acc[t] = simd::fmadd<A>(qv, simd::load_lanes<A>(kt[t] + d, 0, dh - d, 0.0f), acc[t]);
  }
  const V r = simd::hsum_rows<A>(acc) * V(scale);
  if (nk == W) {
    simd::store<A>(s, r);
  } else {
    simd::store_lanes<A>(s, 0, nk, r);
  }
}

// o[0, NV*W) = inv * sum_j p[j] v[j*ldv + 0, NV*W) over unmasked j: even and
// odd j in two sets of accumulators (two fma chains per vector instead of
// one, so the fma latency is hidden), added at the end.
template <class A, int NV>
DFP_INLINE void pv(int lk, const float* p, const std::uint8_t* mask, const float* v, int ldv, float inv, float* o) {
  using V = simd::vf<A>;
  constexpr int W = simd::width<A>;
  V acc[2][NV];
#pragma GCC unroll 4
  for (int t = 0; t < NV; ++t) acc[0][t] = acc[1][t] = V(0.0f);
  auto add = [&](int j, V (&a)[NV]) {
    if (mask && mask[j]) return;
    const V pj(p[j]);
    const float* vj = v + std::size_t(j) * ldv;
#pragma GCC unroll 4
    for (int t = 0; t < NV; ++t) a[t] = simd::fmadd<A>(pj, simd::load<A>(vj + t * W), a[t]);
  };
  int j = 0;
  for (; j + 2 <= lk; j += 2) {
    add(j, acc[0]);
    add(j + 1, acc[1]);
  }
  if (j < lk) add(j, acc[0]);
#pragma GCC unroll 4
  for (int t = 0; t < NV; ++t) simd::store<A>(o + t * W, (acc[0][t] + acc[1][t]) * V(inv));
}

// The same for the last n < W columns.
template <class A>
inline void pv_tail(int lk, const float* p, const std::uint8_t* mask, const float* v, int ldv, float inv, int n,
                    float* o) {
  using V = simd::vf<A>;
  V acc(0.0f);
  for (int j = 0; j < lk; ++j) {
    if (mask && mask[j]) continue;
    acc = simd::fmadd<A>(V(p[j]), simd::load_lanes<A>(v + std::size_t(j) * ldv, 0, n, 0.0f), acc);
  }
  simd::store_lanes<A>(o, 0, n, acc * V(inv));
}

}  // namespace attention_detail

template <class A>
void f32_attention::operator()(A, int lq, int lk, int heads, int dh, float scale, const float* q, int ldq,
                               const float* k, int ldk, const float* v, int ldv, const std::uint8_t* key_mask,
                               float* o, int ldo, int h0, int h1, float* scratch) const {
  using namespace attention_detail;
  constexpr int W = simd::width<A>;
  (void)heads;
  int live = 0;
  for (int j = 0; j < lk; ++j) live += !(key_mask && key_mask[j]);
  const float ninf = -__builtin_huge_valf();
  for (int h = h0; h < h1; ++h) {
    const std::size_t hc = std::size_t(h) * dh;
    for (int i = 0; i < lq; ++i) {
      float* oi = o + std::size_t(i) * ldo + hc;
      if (live == 0) {
        for (int d = 0; d < dh; ++d) oi[d] = 0.0f;
        continue;
      }
      const float* qi = q + std::size_t(i) * ldq + hc;
      for (int j = 0; j < lk; j += W) {
        scores<A>(dh, scale, qi, k + std::size_t(j) * ldk + hc, ldk, lk - j < W ? lk - j : W, scratch + j);
      }
      if (key_mask) {
        for (int j = 0; j < lk; ++j) scratch[j] = key_mask[j] ? ninf : scratch[j];
      }
      const float mx = softmax_detail::row_max<A>(lk, scratch);
      const float inv = 1.0f / softmax_detail::exp_sub_sum<A>(lk, scratch, mx);
      const float* vh = v + hc;
      int d = 0;
      for (; d + 4 * W <= dh; d += 4 * W) pv<A, 4>(lk, scratch, key_mask, vh + d, ldv, inv, oi + d);
      const int left = (dh - d) / W;
      if (left == 3) pv<A, 3>(lk, scratch, key_mask, vh + d, ldv, inv, oi + d);
      if (left == 2) pv<A, 2>(lk, scratch, key_mask, vh + d, ldv, inv, oi + d);
      if (left == 1) pv<A, 1>(lk, scratch, key_mask, vh + d, ldv, inv, oi + d);
      d += left * W;
      if (d < dh) pv_tail<A>(lk, scratch, key_mask, vh + d, ldv, inv, dh - d, oi + d);
    }
  }
}

}  // namespace dfp::kernels
