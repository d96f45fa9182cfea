// The denoiser's blocks (MODEL.md sections 4 and 6): the DFP DiT block
// (adaLN-Zero), DP's DiT block, the final layer and the input MLP, each on
// kRows rows (a template argument: the generated sets know their row counts;
// the generic policy takes kRows = 0 and the rows of the call).
//
// A DFP block is six team steps, each split by heads or by output columns
// (never inside a reduction, so 1 and 2 threads give the same bits):
//  1. norm1 + adaLN(shift1, scale1) on the A side -> one GEMM over this
//     member's heads' Q, K and V columns of the fused in_proj -> those heads'
//     self-attention per branch; no barrier between the GEMM and the attention;
//  2. out_proj, h += gate1 (.) in the epilogue, by columns;
//  3. norm2 + adaLN(shift2, scale2) -> cross Q of this member's heads ->
//     cross-attention over the plan's cached K^T and V of C (attention_kt);
//  4. cross out_proj, h += gate2 (.), by columns;
//  5. norm3 + adaLN(shift3, scale3) -> fc1, bias + GELU_tanh, by columns;
//  6. fc2, h += gate3 (.), by columns.
// DP's block follows DP: gated self-attention (the neighbour mask on the
// keys) and mlp1, then cross-attention and mlp2 storing h without residuals.
//
// The policy P has D, heads, dh, scale, linear<Site, kRows>(),
// col_align<Site, kRows>(), attention() and attention_kt().
#pragma once

#include <cstddef>

#include "runtime/blocks/blocks.h"
#include "runtime/blocks/sites.h"
#include "runtime/core/team.h"

namespace dfp::blocks {

namespace dit_detail {


// `a` over columns [0, n) split by p.col_align<S, R>() columns.
template <Site S, int R, class P>
void by_columns(const P& p, Team& team, int n, kernels::LinearArgs a) {
  team.split(n, p.template col_align<S, R>(), long(a.m) * n * a.w.k, [&](int n0, int n1, int) {
    kernels::LinearArgs s = a;
    s.n0 = n0;
    s.n1 = n1;
    p.template linear<S, R>(s);
  });
}

// One team step by heads: norm (+ adaLN) on the A side of this member's
// heads' Q, K and V columns of the fused in_proj (one A side for the three
// ranges), then `attend(h0, h1, member)`.
template <int R, class P, class F>
void qkv_heads(const P& p, const DitCall& c, const kernels::RowNorm& norm, long work, F&& attend) {
  const int D = p.D, dh = p.dh, rows = R ? R : c.rows;
  c.team->split(p.heads, 1, work, [&](int h0, int h1, int member) {
    kernels::LinearArgs a = linear_args(rows, c.h, D, &norm, c.w->attn.in, c.qkv, 3 * D);
    a.n0 = h0 * dh;
    a.n1 = h1 * dh;
    a.ranges = 3;
    a.range_stride = D;
    p.template linear<Site::dit_qkv, R>(a);
    attend(h0, h1, member);
  });
}

// One team step by heads: norm (+ adaLN) -> cross-attention Q of this
// member's heads -> attention over the plan's cached K^T and V of C.
template <int R, class P>
void cross_heads(const P& p, const DitCall& c, const kernels::RowNorm& norm) {
  const int D = p.D, dh = p.dh, rows = R ? R : c.rows;
  c.team->split(p.heads, 1, long(rows) * D * D + 2L * rows * c.ldkt * D, [&](int h0, int h1, int member) {
    kernels::LinearArgs a = linear_args(rows, c.h, D, &norm, c.w->cross.in, c.q, D);
    a.n0 = h0 * dh;
    a.n1 = h1 * dh;
    p.template linear<Site::dit_cross_q, R>(a);
    p.attention_kt(rows, c.q, D, c.kt, c.ldkt, c.kv + 2 * D, 3 * D, c.o, D, h0, h1, c.attn_scratch[member]);
  });
}

}  // namespace dit_detail

template <class P, int kRows>
void dfp_dit_block(const P& p, const DitCall& c) {
  using namespace dit_detail;
  const rt::DitBlock& w = *c.w;
  Team& team = *c.team;
  const int D = p.D, rows = kRows ? kRows : c.rows, N = c.tokens;
  const long proj = long(rows) * D * D;
  const kernels::RowNorm n1{w.norm1.w, w.norm1.b, c.table, c.table_ld, 0, c.rowt};
  const kernels::RowNorm n2{w.norm2.w, w.norm2.b, c.table, c.table_ld, 3 * D, c.rowt};
  const kernels::RowNorm n3{w.norm3.w, w.norm3.b, c.table, c.table_ld, 6 * D, c.rowt};

  // 1. norm1 -> QKV (this member's heads) -> self-attention per branch.
  qkv_heads<kRows>(p, c, n1, 3 * proj + 2L * rows * N * D, [&](int h0, int h1, int member) {
    for (int g = 0; g < rows / N; ++g) {
      const float* q = c.qkv + std::size_t(g) * N * 3 * D;
      p.attention(N, N, q, 3 * D, q + D, 3 * D, q + 2 * D, 3 * D, nullptr, c.o + std::size_t(g) * N * D, D, h0, h1,
                  c.attn_scratch[member]);
    }
  });
  // 2. out_proj, h += gate1 (.).
  kernels::LinearArgs out = linear_args(rows, c.o, D, nullptr, w.attn.out, c.h, D);
  out.e.gate = c.gates;
  out.e.ldg = 3 * D;
  out.e.accumulate = true;
  by_columns<Site::dit_out, kRows>(p, team, D, out);
  // 3. norm2 -> cross Q (this member's heads) -> cross-attention over the cached K^T, V.
  cross_heads<kRows>(p, c, n2);
  // 4. cross out_proj, h += gate2 (.).
  out.w = w.cross.out.p;
  out.e.gate = c.gates + D;
  by_columns<Site::dit_cross_out, kRows>(p, team, D, out);
  // 5-6. norm3 -> fc1 + GELU_tanh; fc2, h += gate3 (.).
  kernels::LinearArgs up = linear_args(rows, c.h, D, &n3, w.mlp.fc1, c.hidden, 4 * D);
  up.e.act = kernels::Act::gelu_tanh;
  by_columns<Site::dit_fc1, kRows>(p, team, 4 * D, up);
  kernels::LinearArgs down = linear_args(rows, c.hidden, 4 * D, nullptr, w.mlp.fc2, c.h, D);
  down.e.gate = c.gates + 2 * D;
  down.e.ldg = 3 * D;
  down.e.accumulate = true;
  by_columns<Site::dit_fc2, kRows>(p, team, D, down);
}

template <class P, int kRows>
void dp_dit_block(const P& p, const DitCall& c) {
  using namespace dit_detail;
  const rt::DitBlock& w = *c.w;
  Team& team = *c.team;
  const int D = p.D, rows = kRows ? kRows : c.rows;
  const long proj = long(rows) * D * D;
  // One time per call: every row's modulation is table row rowt[0].
  const float* mod = c.table + std::size_t(c.rowt[0]) * c.table_ld;
  const kernels::RowNorm n1{w.norm1.w, w.norm1.b, c.table, c.table_ld, 0, c.rowt};
  const kernels::RowNorm n2{w.norm2.w, w.norm2.b, c.table, c.table_ld, 3 * D, c.rowt};
  const kernels::RowNorm n3{w.norm3.w, w.norm3.b};
  const kernels::RowNorm n4{w.norm4.w, w.norm4.b};

  // 1. norm1 + adaLN(shift_msa, scale_msa) -> QKV (this member's heads) ->
  // masked self-attention within each group of c.tokens rows (a candidate).
  const int T = c.tokens;
  qkv_heads<kRows>(p, c, n1, 3 * proj + 2L * rows * T * D, [&](int h0, int h1, int member) {
    for (int g = 0; g < rows / T; ++g) {
      const float* q = c.qkv + std::size_t(g) * T * 3 * D;
      p.attention(T, T, q, 3 * D, q + D, 3 * D, q + 2 * D, 3 * D, c.key_mask + std::size_t(g) * T,
                  c.o + std::size_t(g) * T * D, D, h0, h1, c.attn_scratch[member]);
    }
  });
  // 2. out_proj, h += gate_msa (.) (one gate row for every row).
  kernels::LinearArgs out = linear_args(rows, c.o, D, nullptr, w.attn.out, c.h, D);
  out.e.gate = mod + 2 * D;
  out.e.ldg = 0;
  out.e.accumulate = true;
  by_columns<Site::dit_out, kRows>(p, team, D, out);
  // 3-4. norm2 + adaLN(shift_mlp, scale_mlp) -> mlp1.fc1 + GELU_tanh; mlp1.fc2, h += gate_mlp (.).
  kernels::LinearArgs up = linear_args(rows, c.h, D, &n2, w.mlp.fc1, c.hidden, 4 * D);
  up.e.act = kernels::Act::gelu_tanh;
  by_columns<Site::dit_fc1, kRows>(p, team, 4 * D, up);
  kernels::LinearArgs down = linear_args(rows, c.hidden, 4 * D, nullptr, w.mlp.fc2, c.h, D);
  down.e.gate = mod + 5 * D;
  down.e.ldg = 0;
  down.e.accumulate = true;
  by_columns<Site::dit_fc2, kRows>(p, team, D, down);
  // 5. norm3 -> cross Q (this member's heads) -> cross-attention; out_proj stores h.
  cross_heads<kRows>(p, c, n3);
  by_columns<Site::dp_cross_out, kRows>(p, team, D, linear_args(rows, c.o, D, nullptr, w.cross.out, c.h, D));
  // 6. norm4 -> mlp2.fc1 + GELU_tanh; mlp2.fc2 stores h.
  kernels::LinearArgs up2 = linear_args(rows, c.h, D, &n4, w.mlp2.fc1, c.hidden, 4 * D);
  up2.e.act = kernels::Act::gelu_tanh;
  by_columns<Site::dp_mlp2_fc1, kRows>(p, team, 4 * D, up2);
  by_columns<Site::dp_mlp2_fc2, kRows>(p, team, D, linear_args(rows, c.hidden, 4 * D, nullptr, w.mlp2.fc2, c.h, D));
}

// Two team steps split by output columns: adaLN(norm_final(h)) (once, on the
// caller) -> proj.0 LayerNorm on the A side of proj.1 + GELU_tanh; proj.3
// LayerNorm on the A side of proj.4.
template <class P, int kRows>
void final_layer(const P& p, const FinalCall& c) {
  using namespace dit_detail;
  const rt::FinalLayer& w = *c.w;
  const int D = p.D, rows = kRows ? kRows : c.rows;
  p.layernorm_modulated(rows, D, c.h, w.norm_final, c.table, 2 * D, 0, c.rowt, c.a);
  const kernels::RowNorm n0{w.proj0.w, w.proj0.b};
  const kernels::RowNorm n3{w.proj3.w, w.proj3.b};
  kernels::LinearArgs up = linear_args(rows, c.a, D, &n0, w.proj1, c.hidden, 4 * D);
  up.e.act = kernels::Act::gelu_tanh;
  by_columns<Site::fin_proj1, kRows>(p, *c.team, 4 * D, up);
  by_columns<Site::fin_proj4, kRows>(p, *c.team, w.proj4.p.n, linear_args(rows, c.hidden, 4 * D, &n3, w.proj4, c.out, w.proj4.p.n));
}

// preproj, Mlp(token_dim -> 512 -> D, GELU), by output columns.
template <class P>
void preproj(const P& p, const PreprojCall& c) {
  using namespace dit_detail;
  kernels::LinearArgs up = linear_args(c.rows, c.x, c.w->fc1.p.k, nullptr, c.w->fc1, c.hidden, c.w->fc1.p.n);
  up.e.act = kernels::Act::gelu_erf;
  by_columns<Site::pre_fc1, 0>(p, *c.team, c.w->fc1.p.n, up);
  by_columns<Site::pre_fc2, 0>(p, *c.team, c.w->fc2.p.n,
                               linear_args(c.rows, c.hidden, c.w->fc2.p.k, nullptr, c.w->fc2, c.y, c.w->fc2.p.n));
}

}  // namespace dfp::blocks
