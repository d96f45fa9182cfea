// The encoder's fusion block (DP's SelfAttentionBlock, MODEL.md section 3)
// on x [tokens][D] in two team steps, one barrier between them:
//  1. split by heads: norm1 on the A side of the Q columns of this member's
//     heads, the K and V columns of those heads from the un-normalised x
//     (one pass over x for both), then the masked self-attention of those
//     heads; no barrier between the GEMMs and the attention;
//  2. split by rows (whole register tiles): out_proj of this member's rows
//     with x += (.) in the epilogue, then norm2 on the A side of fc1 with
//     bias + GELU (erf) in the epilogue, fc2 with x += (.). A row's MLP
//     needs only that row, so no barrier follows out_proj.
// Every reduction is inside one kernel call over one row or one output, so
// 1 and 2 threads give the same bits.
//
// The policy F has D, heads, dh, scale, linear<Site>(), row_align<Site>()
// and attention().
#pragma once

#include <cstddef>

#include "runtime/blocks/blocks.h"
#include "runtime/blocks/sites.h"
#include "runtime/core/team.h"

namespace dfp::blocks {

template <class F>
void fusion_block(const F& p, const FusionCall& c) {
  using kernels::Act;
  const rt::FusionBlock& w = *c.w;
  Team& team = *c.team;
  const int D = p.D, heads = p.heads, dh = p.dh, n = c.tokens;
  float* const x = c.x;
  const long proj = long(n) * D * D;
  const kernels::RowNorm n1{w.norm1.w, w.norm1.b};
  const kernels::RowNorm n2{w.norm2.w, w.norm2.b};

  // 1. norm1 -> Q, x -> K, V (this member's heads) -> masked self-attention.
  team.split(heads, 1, 3 * proj + 2L * n * n * D, [&](int h0, int h1, int member) {
    kernels::LinearArgs a = linear_args(n, x, D, &n1, w.attn.in, c.qkv, 3 * D);
    a.n0 = h0 * dh;
    a.n1 = h1 * dh;
    p.template linear<Site::fus_q>(a);
    a.norm = nullptr;
    a.n0 += D;
    a.n1 += D;
    a.ranges = 2;
    a.range_stride = D;
    p.template linear<Site::fus_kv>(a);
    p.attention(n, n, c.qkv, 3 * D, c.qkv + D, 3 * D, c.qkv + 2 * D, 3 * D, c.key_mask, c.o, D, h0, h1,
                c.attn_scratch[member]);
  });

  // 2. by rows: out_proj + residual, norm2 -> fc1 + GELU (erf) -> fc2 + residual.
  const int align = p.template row_align<Site::fus_fc1>();
  team.split(n, align, 9 * proj, [&](int b, int e, int) {
    const std::size_t r0 = std::size_t(b);
    kernels::LinearArgs out = linear_args(e - b, c.o + r0 * D, D, nullptr, w.attn.out, x + r0 * D, D);
    out.e.accumulate = true;
    p.template linear<Site::fus_out>(out);
    kernels::LinearArgs up = linear_args(e - b, x + r0 * D, D, &n2, w.mlp.fc1, c.hidden + r0 * 4 * D, 4 * D);
    up.e.act = Act::gelu_erf;
    p.template linear<Site::fus_fc1>(up);
    kernels::LinearArgs down = linear_args(e - b, c.hidden + r0 * 4 * D, 4 * D, nullptr, w.mlp.fc2, x + r0 * D, D);
    down.e.accumulate = true;
    p.template linear<Site::fus_fc2>(down);
  });
}

}  // namespace dfp::blocks
