// The generic policy of the blocks: the model's sizes as run-time values and
// the dispatched, run-time-sized kernels (kernels/kernels.h), for any model.
// A generated set (codegen/) has the same members with every size a constant
// and fixed-shape kernels behind linear<>().
#pragma once

#include <cstddef>

#include "kernels/kernels.h"
#include "runtime/blocks/blocks.h"
#include "runtime/blocks/sites.h"

namespace dfp::blocks {

struct GenericKernels {
  template <Site, int = 0>
  static void linear(const kernels::LinearArgs& a) {
    kernels::linear(a);
  }
  // Team slices of output columns / rows: whole panels, whole 12-row tiles.
  template <Site, int = 0>
  static constexpr int col_align() {
    return kernels::kPackAlign;
  }
  template <Site, int = 0>
  static constexpr int row_align() {
    return 12;
  }
  static void layernorm(int rows, int n, const float* x, const rt::Norm& w, float* y) {
    kernels::layernorm(rows, n, x, n, w.w, w.b, 1e-5f, nullptr, nullptr, 0, y, n);
  }
  // Rows of x [rows][n] normalised, then modulated by their table row
  // (shift at column `shift`, scale at `shift + n`); rows sharing a table
  // row share one call.
  static void layernorm_modulated(int rows, int n, const float* x, const rt::Norm& w, const float* table, int ld,
                                  int shift, const int* rowt, float* y) {
    for_each_run(rows, rowt, [&](int r0, int r1) {
      const float* row = table + std::size_t(rowt[r0]) * ld + shift;
      kernels::layernorm(r1 - r0, n, x + std::size_t(r0) * n, n, w.w, w.b, 1e-5f, row, row + n, 0,
                         y + std::size_t(r0) * n, n);
    });
  }
};

// The sizes of a mixer encoder, at run time.
struct GenericMixer : GenericKernels {
  int steps, features, tokens, channels;
  explicit GenericMixer(const MixerSizes& s)
      : steps(s.steps), features(s.features), tokens(s.tokens), channels(s.channels) {}
};

// The sizes of the fusion and DiT blocks, at run time.
struct GenericModel : GenericKernels {
  int D, heads, dh, context;
  float scale;
  explicit GenericModel(const Dims& d) : D(d.D), heads(d.heads), dh(d.dh), context(d.context), scale(d.scale) {}
  void attention(int lq, int lk, const float* q, int ldq, const float* k, int ldk, const float* v, int ldv,
                 const std::uint8_t* key_mask, float* o, int ldo, int h0, int h1, float* scratch) const {
    kernels::attention(lq, lk, heads, dh, scale, q, ldq, k, ldk, v, ldv, key_mask, o, ldo, h0, h1, scratch);
  }
  // Cross-attention over the `context` keys of K^T.
  void attention_kt(int lq, const float* q, int ldq, const float* kt, int ldkt, const float* v, int ldv, float* o,
                    int ldo, int h0, int h1, float* scratch) const {
    kernels::attention_kt(lq, context, dh, scale, q, ldq, kt, ldkt, v, ldv, o, ldo, h0, h1, scratch);
  }
};

}  // namespace dfp::blocks
