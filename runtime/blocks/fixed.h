// The policy of a generated kernel set (codegen/): the blocks' kernels for
// one ISA path, with a fixed-shape kernel (kernels/f32-linear-fixed.h) for
// every linear site and row count the generator emitted a shape for, and the
// run-time-sized kernel for any other. Included only by the generated units,
// each compiled with its ISA's flags (the policy is a template on the xsimd
// architecture, so no inline code is shared between units of different ISAs).
//
// Shape<Site, R>::type is the kernels::fixed::Linear of the site on R rows
// (R = 0: rows known at run time), or void.
#pragma once

#include <type_traits>

#include "kernels/f32-attention.h"
#include "kernels/f32-layernorm.h"
#include "kernels/f32-linear-fixed.h"
#include "runtime/blocks/blocks.h"
#include "runtime/blocks/sites.h"

namespace dfp::blocks {

template <class A, template <Site, int> class Shape>
struct FixedKernels {
  template <Site S, int R>
  using shape = typename Shape<S, R>::type;

  template <Site S, int R = 0>
  static void linear(const kernels::LinearArgs& a) {
    if constexpr (std::is_void_v<shape<S, R>>) {
      kernels::linear(a);
    } else {
      kernels::fixed::linear<A, shape<S, R>>(a);
    }
  }
  // Team slices of output columns: whole register blocks of the site's tile.
  template <Site S, int R = 0>
  static constexpr int col_align() {
    if constexpr (std::is_void_v<shape<S, R>>) {
      return kernels::kPackAlign;
    } else {
      return shape<S, R>::NV * kernels::simd::width<A>;
    }
  }
  // Team slices of rows: whole register tiles.
  template <Site S, int R = 0>
  static constexpr int row_align() {
    if constexpr (std::is_void_v<shape<S, R>>) {
      return 12;
    } else {
      return shape<S, R>::MR;
    }
  }
  static void layernorm(int rows, int n, const float* x, const rt::Norm& w, float* y) {
    kernels::f32_layernorm{}(A{}, rows, n, x, n, w.w, w.b, 1e-5f, nullptr, nullptr, 0, y, n);
  }
  static void layernorm_modulated(int rows, int n, const float* x, const rt::Norm& w, const float* table, int ld,
                                  int shift, const int* rowt, float* y) {
    for_each_run(rows, rowt, [&](int r0, int r1) {
      const float* row = table + std::size_t(rowt[r0]) * ld + shift;
      kernels::f32_layernorm{}(A{}, r1 - r0, n, x + std::size_t(r0) * n, n, w.w, w.b, 1e-5f, row, row + n, 0,
                               y + std::size_t(r0) * n, n);
    });
  }
};

// A generated set's model-wide policy: the sizes as constants.
template <class A, template <Site, int> class Shape, int kD, int kHeads, int kContext>
struct FixedModel : FixedKernels<A, Shape> {
  static constexpr int D = kD, heads = kHeads, dh = kD / kHeads, context = kContext;
  float scale;  // 1 / sqrt(dh), as the generic policy computes it
  explicit FixedModel(float s) : scale(s) {}
  void attention(int lq, int lk, const float* q, int ldq, const float* k, int ldk, const float* v, int ldv,
                 const std::uint8_t* key_mask, float* o, int ldo, int h0, int h1, float* scratch) const {
    kernels::f32_attention{}(A{}, lq, lk, heads, dh, scale, q, ldq, k, ldk, v, ldv, key_mask, o, ldo, h0, h1,
                             scratch);
  }
  void attention_kt(int lq, const float* q, int ldq, const float* kt, int ldkt, const float* v, int ldv, float* o,
                    int ldo, int h0, int h1, float* scratch) const {
    kernels::attention_kt(lq, context, dh, scale, q, ldq, kt, ldkt, v, ldv, o, ldo, h0, h1, scratch);
  }
};

// A generated set's policy of one mixer encoder.
template <class A, template <Site, int> class Shape, int kSteps, int kFeatures, int kTokens, int kChannels>
struct FixedMixer : FixedKernels<A, Shape> {
  static constexpr int steps = kSteps, features = kFeatures, tokens = kTokens, channels = kChannels;
};

}  // namespace dfp::blocks
