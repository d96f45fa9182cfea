// Flow Planner's decoder blocks (FLOW_PLANNER.md 4.3-4.5): the MMDiT block
// over the three modalities (0 agents + static, width E; 1 lanes, E;
// 2 trajectory chunks, D), and the tail after the last block (RMSNorm, the
// E -> D in-projections, PostFusion, the pooled MLP). Each is a sequence of
// team steps split by output columns or by heads, never inside a
// reduction, so 1 and 2 threads give the same bits.
//
// MMDiT block, five team steps:
//  1. per modality: LN_noaffine(H_m) * gamma + beta on the A side
//     (RowNorm::table_affine, no "1 +") -> in_proj.m (no bias) -> the Q, K, V
//     columns of this member's slice, for all N tokens in the order
//     [H0; H1; H2]; the same member lays its Q columns out head-major
//     (qhm [heads][N][dh]) and its K columns transposed (K^T [I][ldN]);
//  2. the distance-bias taus T = qhm read as N rows of I values (the raw
//     reshape of upstream: row i mixes the heads, as checkpoints were
//     trained) -> gen_taus, by columns;
//  3. per head: S = Q_h K_h^T / sqrt(dh), padding keys set to -FLT_MAX, then
//     S -= tau_h(i, j) * dist(i, j), tau_h(i, j) = T[i][j * heads + h] of
//     upstream's gen_taus, bound with its columns in the order h * N + j
//     (runtime/weights.cpp), so T[i][h * N + j] here;
//     softmax over the keys; O_h = P V_h;
//  4. per modality: H_m += (O[rows of m] out_proj.m^T) (.) ag_m;
//  5. per modality: LN_noaffine(H_m) * gamma' + beta' -> ffn.0 + GELU (erf);
//     ffn.3, H_m += (.) (.) fg_m.
// A modality's modulation rows are [ag | fg | gamma | beta | gamma' | beta']
// (6 w_m floats): modalities 0 and 1 one row for every token (ld 0), the
// trajectory one row per chunk.
//
// The policy P has D, heads, dh and scale (and what fusion_block needs);
// each linear layer is a site of runtime/blocks/sites.inc (mm_*, fp_*; the
// context modalities 0 and 1 share their sites), run by p.linear<Site, R>():
// the dispatched run-time-sized kernel (the generic set) or the site's
// fixed-shape kernel for the modality's R rows (a generated set: the
// template arguments R0, R1, R2 of mmdit_block and fp_tail are the model's
// row counts; 0 = rows at run time). Team slices of a site's columns are
// whole units of p.col_align<Site, R>().
#pragma once

#include <cfloat>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <numeric>

#include "runtime/blocks/blocks.h"
#include "runtime/blocks/flow_weights.h"
#include "runtime/blocks/fusion.h"
#include "runtime/blocks/sites.h"
#include "runtime/core/team.h"

namespace dfp::blocks {

// One MMDiT block on the tokens of the three modalities of one CFG branch.
// Pointers into the session's arena; rows and widths per modality.
// mmdit_block(p, calls, nb) runs nb of them (the branches of one
// evaluation), which share w, dims, rows, widths and team.
struct MmditCall {
  const rt::MmditBlock* w;
  const Dims* dims;
  int rows[3];                 // A_n + S_n, L_n, K
  int width[3];                // E, E, D
  float* h[3];                 // H_m [rows_m][width_m], updated in place
  const float* mod[3];         // modulation rows [ag | fg | gamma | beta | gamma' | beta'], 6 width_m each
  int mod_ld[3];               // floats between the rows of consecutive tokens (0: one row for all)
  const int* rowt[3];          // the modulation row of each token row (from row 0 of mod[m])
  const float* dist;           // [N][N]
  const std::uint8_t* key_mask;  // [N], 1 = padding
  float *qkv, *qhm, *taus, *kt, *o, *hidden;  // [N][3I], [N][I], [N][N heads], [I][packed_ld(N)], [N][I], ffn hidden
  float* const* attn_scratch;  // per team member, N * packed_ld(N) floats
  Team* team;
};

// RMSNorm, the in-projections, PostFusion and the pooled MLP after the last
// block, of one CFG branch (fp_tail runs nb of them, as mmdit_block does).
struct FpTailCall {
  const rt::FpDecoder* w;
  const Dims* dims;
  int rows[3], width[3];
  float* h[3];
  float* t;                        // [N][D]
  const std::uint8_t* post_mask;   // [N], 1 = a key PostFusion ignores (a valid context token)
  float *qkv, *o, *hidden;         // [N][3D], [N][D], [N][4D]
  float *pooled, *pool_hidden, *pool_out;
  float* const* attn_scratch;      // per team member, >= N floats
  Team* team;
};

// The decoder runs the CFG branches of an evaluation together: each team
// step does its share of the columns (or heads, rows) for every branch, so
// a member reads its share of a block's weights once per evaluation, not
// once per branch (the decoder's weights, ~45 MB at the published
// sizes, do not stay in cache from one evaluation to the next).
inline constexpr int kMaxBranches = 2;

namespace mmdit_detail {


// The row offset of modality m in the joint token order [H0; H1; H2].
template <class C>
int offset_of(const C& c, int m) {
  return m == 0 ? 0 : m == 1 ? c.rows[0] : c.rows[0] + c.rows[1];
}

// Columns [n0, n1) of `a` (whole units of the site's col_align, or up to
// its last column) on site S's kernel for R rows (0: rows at run time).
template <Site S, int R = 0, class P>
void columns(const P& p, kernels::LinearArgs a, int n0, int n1) {
  a.n0 = n0;
  a.n1 = n1;
  if (a.m > 0 && n1 > n0) p.template linear<S, R>(a);
}

// Modality m's site: the context modalities (0, 1) share one, the
// trajectory (2) has its own; R0, R1, R2 the modalities' row counts (0: at
// run time), so each modality runs the kernel of its own row count.
template <Site Ctx, Site Traj, int R0, int R1, int R2, class P>
void columns_of(int m, const P& p, const kernels::LinearArgs& a, int n0, int n1) {
  if (m == 2)
    columns<Traj, R2>(p, a, n0, n1);
  else if (m == 1)
    columns<Ctx, R1>(p, a, n0, n1);
  else
    columns<Ctx, R0>(p, a, n0, n1);
}
template <Site Ctx, Site Traj, int R0, int R1, int R2, class P>
constexpr int col_align_of(int m, const P&) {
  return m == 2   ? P::template col_align<Traj, R2>()
         : m == 1 ? P::template col_align<Ctx, R1>()
                  : P::template col_align<Ctx, R0>();
}

// One row of joint-attention scores s [n]: s * scale, padding keys set to
// -FLT_MAX, minus tau (.) dist. Unaliased contiguous rows (restrict on the
// parameters, which GCC honours where it ignores restrict locals), so the
// compiler vectorises it.
static inline void bias_row(int n, float* __restrict s, const float* __restrict tau, const float* __restrict dist,
                            const std::uint8_t* __restrict mask, float scale) {
  for (int j = 0; j < n; ++j) {
    const float a = s[j] * scale, b = tau[j] * dist[j];
    s[j] = (mask[j] ? -FLT_MAX : a) - b;
  }
}

// A member's share [b, e) of `n` columns in whole units of `unit`, from its
// share [s0, s1) of `total` units.
static inline void share(int n, int unit, int s0, int s1, int total, int* b, int* e) {
  const int units = (n + unit - 1) / unit;
  *b = int(long(units) * s0 / total) * unit;
  *e = std::min(n, int(long(units) * s1 / total) * unit);
}

}  // namespace mmdit_detail

// R0, R1, R2: the modalities' row counts when the policy's kernels know
// them (every call's rows then equal them), else 0.
template <class P, int R0 = 0, int R1 = 0, int R2 = 0>
void mmdit_block(const P& p, const MmditCall* cs, int nb) {
  using namespace mmdit_detail;
  using kernels::Act;
  const MmditCall& c0 = cs[0];
  const rt::MmditBlock& w = *c0.w;
  Team& team = *c0.team;
  const int heads = p.heads, dh = p.dh, I = heads * dh, N = c0.rows[0] + c0.rows[1] + c0.rows[2];
  const int ldkt = kernels::packed_ld(N);
  constexpr int kSlices = 64;  // column slices of the three modalities' GEMMs, shared out in proportion
  kernels::RowNorm attn_norm[kMaxBranches][3], ff_norm[kMaxBranches][3];
  for (int b = 0; b < nb; ++b)
    for (int m = 0; m < 3; ++m) {
      const int wm = c0.width[m];
      attn_norm[b][m] = kernels::RowNorm{nullptr, nullptr, cs[b].mod[m], 6 * wm, 2 * wm, cs[b].rowt[m], true};
      ff_norm[b][m] = kernels::RowNorm{nullptr, nullptr, cs[b].mod[m], 6 * wm, 4 * wm, cs[b].rowt[m], true};
    }
  long work = 0;
  for (int m = 0; m < 3; ++m) work += long(nb) * c0.rows[m] * c0.width[m] * 3 * I;

  // 1. adaLN'd A sides -> Q, K, V of this member's columns; Q head-major, K^T.
  // One column range for the three modalities: whole units of both sites' tiles.
  constexpr int RN = R0 && R1 && R2 ? R0 + R1 + R2 : 0;  // the joint token count
  constexpr int qkv_unit =
      std::lcm(std::lcm(P::template col_align<Site::mm_ctx_qkv, R0>(), P::template col_align<Site::mm_ctx_qkv, R1>()),
               P::template col_align<Site::mm_traj_qkv, R2>());
  team.split(kSlices, 1, work, [&](int s0, int s1, int) {
    int b = 0, e = 0;
    share(3 * I, qkv_unit, s0, s1, kSlices, &b, &e);
    if (b >= e) return;
    for (int br = 0; br < nb; ++br) {
      const MmditCall& c = cs[br];
      for (int m = 0; m < 3; ++m) {
        const int r0 = offset_of(c, m);
        columns_of<Site::mm_ctx_qkv, Site::mm_traj_qkv, R0, R1, R2>(
            m, p,
            linear_args(c.rows[m], c.h[m], c.width[m], &attn_norm[br][m], w.in_proj[m], c.qkv + std::size_t(r0) * 3 * I, 3 * I),
            b, e);
      }
      // Q head-major: per token, each head's run of this member's columns is contiguous in both.
      const int qe = std::min(e, I);
      for (int n = 0; n < N && b < qe; ++n) {
        const float* src = c.qkv + std::size_t(n) * 3 * I;
        for (int col = b; col < qe;) {
          const int h = col / dh, run = std::min(qe, (h + 1) * dh) - col;
          std::memcpy(c.qhm + (std::size_t(h) * N + n) * dh + col % dh, src + col, sizeof(float) * std::size_t(run));
          col += run;
        }
      }
      for (int col = std::max(b, I); col < e && col < 2 * I; ++col) {
        float* dst = c.kt + std::size_t(col - I) * ldkt;
        for (int n = 0; n < N; ++n) dst[n] = c.qkv[std::size_t(n) * 3 * I + col];
      }
    }
  });

  // 2. taus = gen_taus(qhm read as [N][I]), by columns.
  const int nt = w.gen_taus.p.n;
  team.split(nt, P::template col_align<Site::mm_taus, RN>(), long(nb) * N * I * nt, [&](int n0, int n1, int) {
    for (int br = 0; br < nb; ++br)
      columns<Site::mm_taus, RN>(p, linear_args(N, cs[br].qhm, I, nullptr, w.gen_taus, cs[br].taus, nt), n0, n1);
  });

  // 3. the distance-biased, masked joint attention of this member's (branch, head) items.
  team.split(nb * heads, 1, 4L * nb * N * N * dh, [&](int i0, int i1, int member) {
    for (int item = i0; item < i1; ++item) {
      const MmditCall& c = cs[item / heads];
      const int h = item % heads;
      float* s = c.attn_scratch[member];
      const kernels::PackedLinear keys{c.kt + std::size_t(h) * dh * ldkt, nullptr, dh, N, ldkt};
      kernels::gemm(N, c.qkv + std::size_t(h) * dh, 3 * I, keys, kernels::Epilogue{}, s, ldkt, 0, N);
      for (int i = 0; i < N; ++i) {
        float* si = s + std::size_t(i) * ldkt;
        bias_row(N, si, c.taus + std::size_t(i) * nt + std::size_t(h) * N, c.dist + std::size_t(i) * N, c.key_mask,
                 p.scale);
        kernels::softmax(N, si);
      }
      const kernels::PackedLinear values{c.qkv + 2 * I + std::size_t(h) * dh, nullptr, N, dh, 3 * I};
      kernels::gemm(N, s, ldkt, values, kernels::Epilogue{}, c.o + std::size_t(h) * dh, I, 0, dh);
    }
  });

  // 4. out_proj.m, H_m += (.) (.) ag_m.
  long out_work = 0;
  for (int m = 0; m < 3; ++m) out_work += long(nb) * c0.rows[m] * I * c0.width[m];
  team.split(kSlices, 1, out_work, [&](int s0, int s1, int) {
    for (int m = 0; m < 3; ++m) {
      const int wm = c0.width[m];
      int b = 0, e = 0;
      share(wm, col_align_of<Site::mm_ctx_out, Site::mm_traj_out, R0, R1, R2>(m, p), s0, s1, kSlices, &b, &e);
      for (int br = 0; br < nb; ++br) {
        const MmditCall& c = cs[br];
        kernels::LinearArgs a =
            linear_args(c.rows[m], c.o + std::size_t(offset_of(c, m)) * I, I, nullptr, w.out_proj[m], c.h[m], wm);
        a.e.gate = c.mod[m];
        a.e.ldg = c.mod_ld[m];
        a.e.accumulate = true;
        columns_of<Site::mm_ctx_out, Site::mm_traj_out, R0, R1, R2>(m, p, a, b, e);
      }
    }
  });

  // 5. LN_noaffine(H_m) * gamma' + beta' -> ffn.0 + GELU (erf); ffn.3, H_m += (.) (.) fg_m.
  long ff_work = 0;
  for (int m = 0; m < 3; ++m) ff_work += 4L * nb * c0.rows[m] * c0.width[m] * c0.width[m];
  auto hidden_of = [&](const MmditCall& c, int m) {
    float* hid = c.hidden;
    for (int k = 0; k < m; ++k) hid += std::size_t(c.rows[k]) * 4 * c.width[k];
    return hid;
  };
  team.split(kSlices, 1, ff_work, [&](int s0, int s1, int) {
    for (int m = 0; m < 3; ++m) {
      const int wm = c0.width[m];
      int b = 0, e = 0;
      share(4 * wm, col_align_of<Site::mm_ctx_fc1, Site::mm_traj_fc1, R0, R1, R2>(m, p), s0, s1, kSlices, &b, &e);
      for (int br = 0; br < nb; ++br) {
        const MmditCall& c = cs[br];
        kernels::LinearArgs a = linear_args(c.rows[m], c.h[m], wm, &ff_norm[br][m], w.ffn[m].fc1, hidden_of(c, m), 4 * wm);
        a.e.act = Act::gelu_erf;
        columns_of<Site::mm_ctx_fc1, Site::mm_traj_fc1, R0, R1, R2>(m, p, a, b, e);
      }
    }
  });
  team.split(kSlices, 1, ff_work, [&](int s0, int s1, int) {
    for (int m = 0; m < 3; ++m) {
      const int wm = c0.width[m];
      int b = 0, e = 0;
      share(wm, col_align_of<Site::mm_ctx_fc2, Site::mm_traj_fc2, R0, R1, R2>(m, p), s0, s1, kSlices, &b, &e);
      for (int br = 0; br < nb; ++br) {
        const MmditCall& c = cs[br];
        kernels::LinearArgs a = linear_args(c.rows[m], hidden_of(c, m), 4 * wm, nullptr, w.ffn[m].fc2, c.h[m], wm);
        a.e.gate = c.mod[m] + wm;
        a.e.ldg = c.mod_ld[m];
        a.e.accumulate = true;
        columns_of<Site::mm_ctx_fc2, Site::mm_traj_fc2, R0, R1, R2>(m, p, a, b, e);
      }
    }
  });
}

// After the last block (FLOW_PLANNER.md 4.4-4.5): per token RMSNorm
// H_m / max(||H_m||, 1e-12) * sqrt(w_m) * g_m; T = [agents_in_proj(H0);
// lane_in_proj(H1); H2]; DP's SelfAttentionBlock on T with the PostFusion
// key mask; pooled = the mean of T over all N tokens (padding included);
// H2 += pooled MLP(LayerNorm(pooled)), one row added to every chunk.
// R0, R1: the context modalities' row counts as in mmdit_block.
template <class P, int R0 = 0, int R1 = 0>
void fp_tail(const P& p, const FpTailCall* cs, int nb) {
  using namespace mmdit_detail;
  const FpTailCall& c0 = cs[0];
  const rt::FpDecoder& w = *c0.w;
  Team& team = *c0.team;
  const int D = p.D, N = c0.rows[0] + c0.rows[1] + c0.rows[2];
  // RMSNorm, by rows (one sum per row, in column order).
  team.split(nb * N, 1, 3L * nb * N * D, [&](int r0, int r1, int) {
    for (int rr = r0; rr < r1; ++rr) {
      const FpTailCall& c = cs[rr / N];
      const int r = rr % N;
      const int m = r < c.rows[0] ? 0 : r < c.rows[0] + c.rows[1] ? 1 : 2;
      const int wm = c.width[m];
      float* x = c.h[m] + std::size_t(r - offset_of(c, m)) * wm;
      double ss = 0;
      for (int k = 0; k < wm; ++k) ss += double(x[k]) * double(x[k]);
      const float norm = std::max(float(std::sqrt(ss)), 1e-12f);
      const float scale = float(std::sqrt(double(wm)));
      const float* g = w.rms[m];
      for (int k = 0; k < wm; ++k) x[k] = x[k] / norm * scale * g[k];
    }
  });
  // T: the context tokens projected to D (or as they are when E = D), then the chunks.
  constexpr int in_unit = std::lcm(P::template col_align<Site::fp_in_proj, R0>(), P::template col_align<Site::fp_in_proj, R1>());
  team.split(D, in_unit, long(nb) * (c0.rows[0] + c0.rows[1]) * c0.width[0] * D,
             [&](int n0, int n1, int) {
               for (int br = 0; br < nb; ++br) {
                 const FpTailCall& c = cs[br];
                 for (int m = 0; m < 2; ++m) {
                   float* t = c.t + std::size_t(offset_of(c, m)) * D;
                   if (w.has_in_proj) {
                     const kernels::LinearArgs a = linear_args(c.rows[m], c.h[m], c.width[m], nullptr, w.in_proj[m], t, D);
                     if (m == 0)
                       columns<Site::fp_in_proj, R0>(p, a, n0, n1);
                     else
                       columns<Site::fp_in_proj, R1>(p, a, n0, n1);
                   } else {
                     for (int r = 0; r < c.rows[m]; ++r)
                       for (int k = n0; k < n1; ++k) t[std::size_t(r) * D + k] = c.h[m][std::size_t(r) * D + k];
                   }
                 }
                 float* t2 = c.t + std::size_t(offset_of(c, 2)) * D;
                 for (int r = 0; r < c.rows[2]; ++r)
                   for (int k = n0; k < n1; ++k) t2[std::size_t(r) * D + k] = c.h[2][std::size_t(r) * D + k];
               }
             });
  for (int br = 0; br < nb; ++br) {
    const FpTailCall& c = cs[br];
    fusion_block(p, FusionCall{&w.post, c.dims, N, c.t, c.post_mask, c.qkv, c.o, c.hidden, c.attn_scratch, &team});
  }
  // pooled = mean over the N tokens, by columns (each a sum in row order).
  team.split(D, 1, long(nb) * N * D, [&](int n0, int n1, int) {
    for (int br = 0; br < nb; ++br)
      for (int k = n0; k < n1; ++k) {
        float s = 0.0f;
        for (int r = 0; r < N; ++r) s += cs[br].t[std::size_t(r) * D + k];
        cs[br].pooled[k] = s / float(N);
      }
  });
  const kernels::RowNorm pn{w.pooled_norm.w, w.pooled_norm.b};
  const int ph = w.pooled_mlp.fc1.p.n;
  team.split(ph, P::template col_align<Site::fp_pool_fc1>(), long(nb) * D * ph, [&](int n0, int n1, int) {
    for (int br = 0; br < nb; ++br) {
      kernels::LinearArgs up = linear_args(1, cs[br].pooled, D, &pn, w.pooled_mlp.fc1, cs[br].pool_hidden, ph);
      up.e.act = kernels::Act::gelu_erf;
      columns<Site::fp_pool_fc1>(p, up, n0, n1);
    }
  });
  team.split(D, P::template col_align<Site::fp_pool_fc2>(), long(nb) * D * ph, [&](int n0, int n1, int) {
    for (int br = 0; br < nb; ++br) {
      const FpTailCall& c = cs[br];
      columns<Site::fp_pool_fc2>(p, linear_args(1, c.pool_hidden, ph, nullptr, w.pooled_mlp.fc2, c.pool_out, D), n0, n1);
      for (int r = 0; r < c.rows[2]; ++r)
        for (int k = n0; k < n1; ++k) c.h[2][std::size_t(r) * D + k] += c.pool_out[k];
    }
  });
}

}  // namespace dfp::blocks
