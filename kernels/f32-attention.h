// Multi-head scaled dot-product attention, f32, for one xsimd architecture.
// Instantiated in kernels/f32-attention-<isa>.cpp.
//
// Per head h in [h0, h1) and query i:
//   scores  s_j = scale * (Q_i . K_j) for unmasked j (dot over d in vector
//           lanes, the partial last vector zero-padded, lanes summed in order),
//           masked keys get -inf;
//   softmax the f32-softmax.h row helpers on scratch[0, lk): max, exp, sum;
//   PV      O_i = (sum_j p_j V_j) * (1 / sum), j ascending, masked keys
//           skipped, up to 4 vectors of d accumulated in registers per pass.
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

#if DFP_KERNELS_X86
extern template DFP_F32_ATTENTION_INSTANCE(arch_sse42);
extern template DFP_F32_ATTENTION_INSTANCE(arch_avx2);
extern template DFP_F32_ATTENTION_INSTANCE(arch_avx512);
#endif

namespace attention_detail {

template <class A>
DFP_INLINE float dot(int dh, const float* a, const float* b) {
  using V = simd::vf<A>;
  constexpr int W = simd::width<A>;
  V acc(0.0f);
  int d = 0;
  for (; d + W <= dh; d += W) acc = simd::fmadd<A>(simd::load<A>(a + d), simd::load<A>(b + d), acc);
  if (d < dh) {
    acc = simd::fmadd<A>(simd::load_lanes<A>(a + d, 0, dh - d, 0.0f), simd::load_lanes<A>(b + d, 0, dh - d, 0.0f),
                         acc);
  }
  return simd::hsum<A>(acc);
}

// o[0, NV*W) = inv * sum_j p[j] v[j*ldv + 0, NV*W) over unmasked j.
template <class A, int NV>
DFP_INLINE void pv(int lk, const float* p, const std::uint8_t* mask, const float* v, int ldv, float inv, float* o) {
  using V = simd::vf<A>;
  constexpr int W = simd::width<A>;
  V acc[NV];
#pragma GCC unroll 4
  for (int t = 0; t < NV; ++t) acc[t] = V(0.0f);
  for (int j = 0; j < lk; ++j) {
    if (mask && mask[j]) continue;
    const V pj(p[j]);
    const float* vj = v + std::size_t(j) * ldv;
#pragma GCC unroll 4
    for (int t = 0; t < NV; ++t) acc[t] = simd::fmadd<A>(pj, simd::load<A>(vj + t * W), acc[t]);
  }
#pragma GCC unroll 4
  for (int t = 0; t < NV; ++t) simd::store<A>(o + t * W, acc[t] * V(inv));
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
      for (int j = 0; j < lk; ++j) {
        scratch[j] = (key_mask && key_mask[j]) ? ninf : dot<A>(dh, qi, k + std::size_t(j) * ldk + hc) * scale;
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
