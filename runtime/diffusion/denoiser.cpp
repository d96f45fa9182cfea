// The denoisers (MODEL.md sections 4 and 6) and their per-plan caches: the
// cross-attention K/V of C, the time embeddings and the adaLN modulation of
// every time of the schedule.
#include <cmath>
#include <cstring>

#include "runtime/diffusion/pipeline.h"
#include "runtime/core/session_util.h"

namespace dfp {

// K and V of C for block `blk` (b.kv), and K^T (b.kt).
void DiffusionPipeline::cross_kv(std::size_t blk) {
  const int D = c_.hidden_dim, Nc = c_.context_tokens(), ldkt = kernels::packed_ld(Nc);
  Buffers& b = *d_;
  linear(Nc, b.C.data(), D, w_.dit[blk].cross.in, kernels::Epilogue{}, b.kv[blk].data(), 3 * D, D, 3 * D);
  kernels::transpose(Nc, D, b.kv[blk].data() + D, 3 * D, b.kt[blk].data(), ldkt);
}

// Time embedding y = r + t_embedder(t) and SiLU(y) for `rows` times.
void DiffusionPipeline::condition(int rows, const double* t) {
  const int D = c_.hidden_dim;
  Buffers& b = *d_;
  for (int i = 0; i < rows; ++i)
    session_util::time_features(t[i], 10000.0, kTimeFeatures, b.time_features.data() + std::size_t(i) * kTimeFeatures);
  time_embedder(rows, b.time_features.data(), b.time_hidden.data(), b.cond.data());
  for (int i = 0; i < rows; ++i) {
    float* y = b.cond.data() + std::size_t(i) * D;
    float* sy = b.cond_silu.data() + std::size_t(i) * D;
    for (int d = 0; d < D; ++d) {
      y[d] += b.r.data()[d];
      sy[d] = y[d];
    }
  }
  kernels::activate(kernels::Act::silu, rows * D, b.cond_silu.data());
}

int DiffusionPipeline::ada_width() const { return (c_.arch == Arch::dfp ? 9 : 6) * c_.hidden_dim; }

float* DiffusionPipeline::block_table(std::size_t blk) {
  return d_->block_mod.data() + blk * std::size_t(table_rows_) * std::size_t(ada_width());
}

// Every block's adaLN modulation and the final layer's (shift, scale) for
// `rows` conditioned times (b.cond_silu), into the tables: one batched GEMM per
// block instead of one per denoiser call.
void DiffusionPipeline::modulation_tables(int rows) {
  const int D = c_.hidden_dim, A = ada_width();
  for (std::size_t blk = 0; blk < w_.dit.size(); ++blk)
    linear(rows, d_->cond_silu.data(), D, w_.dit[blk].ada, kernels::Epilogue{}, block_table(blk), A, 0, A);
  linear(rows, d_->cond_silu.data(), D, w_.final_layer.ada, kernels::Epilogue{}, d_->final_mod.data(), 2 * D, 0, 2 * D);
}

// Block `blk` on the `branches` x `tokens` rows from row r0 of every
// row-indexed buffer, split over `team`, with member `member`'s attention
// scratch first (0 for team_ itself, whose members index from there).
blocks::DitCall DiffusionPipeline::dit_call(std::size_t blk, int r0, int branches, int tokens, const int* rowt,
                                  const std::uint8_t* key_mask, Team& team, int member) {
  Buffers& b = *d_;
  const int D = c_.hidden_dim, Nc = c_.context_tokens();
  const std::size_t R = std::size_t(r0);
  return {&w_.dit[blk], &dims_, branches, tokens, branches * tokens, b.tokens_h.data() + R * D, block_table(blk),
          ada_width(), rowt + r0, b.kv[blk].data(), b.kt[blk].data(), kernels::packed_ld(Nc), key_mask,
          b.attn_qkv.data() + R * 3 * D, b.cross_q.data() + R * D, b.attn_out.data() + R * D, b.mlp_hidden.data() + R * 4 * D,
          b.gates.data() + R * 3 * D, b.scratch_ptrs.data() + member, &team};
}

// Row r's gate1, gate2, gate3 from table row rowt[r] of block `blk`, rows [r0, r0 + rows).
void DiffusionPipeline::copy_gates(std::size_t blk, int r0, int rows, const int* rowt) {
  const int D = c_.hidden_dim, A = ada_width();
  const float* tab = block_table(blk);
  for (int r = r0; r < r0 + rows; ++r) {
    const float* row = tab + std::size_t(rowt[r]) * A;
    float* g = d_->gates.data() + std::size_t(r) * 3 * D;
    std::memcpy(g, row + 2 * D, sizeof(float) * D);
    std::memcpy(g + D, row + 5 * D, sizeof(float) * D);
    std::memcpy(g + 2 * D, row + 8 * D, sizeof(float) * D);
  }
}

// Every DiT block and the final layer on rows [r0, r0 + rows) of h (whole
// groups of the denoiser's tokens: DFP's CFG branches, DP's candidates),
// split over `team`; `member` (of team_) picks the attention scratch of a
// one-member team.
void DiffusionPipeline::blocks_on_rows(int r0, int rows, const int* rowt, float* out, Team& team, int member) {
  const Config& c = c_;
  Buffers& b = *d_;
  const bool dfp = c.arch == Arch::dfp;
  const int D = c.hidden_dim, N = c.denoiser_tokens();
  const std::size_t R = std::size_t(r0);
  const std::uint8_t* mask = dfp ? nullptr : b.dmask.data() + R;
  for (std::size_t blk = 0; blk < w_.dit.size(); ++blk) {
    if (dfp) copy_gates(blk, r0, rows, rowt);
    set_->dit_block(dit_call(blk, r0, rows / N, N, rowt, mask, team, member));
    if (block_trace_) trace_block("denoiser.block." + std::to_string(blk), b.tokens_h.data() + R * D, std::size_t(rows) * D);
  }
  set_->final_layer({&w_.final_layer, &dims_, rows, b.tokens_h.data() + R * D, b.final_mod.data(), rowt + r0,
                     b.final_in.data() + R * D, b.final_hidden.data() + R * 4 * D, out + R * c.token_dim(), &team});
  if (block_trace_) trace_block("denoiser.final_layer", out + R * c.token_dim(), std::size_t(rows) * c.token_dim());
}

// The groups (DFP: each candidate's CFG branches; DP: each candidate) split
// over team_, each member running its groups through every block and the
// final layer on a one-member team: one team step per call instead of one
// per op (a group's rows need no other group's after the preproj; a
// kernel's result per row does not depend on the rows beside it, so the
// bits are those of the column split). DFP_GROUP_SPLIT=0/1 forces it off/on
// (measuring; bench/RESULTS.md).
bool DiffusionPipeline::by_group(int groups) const {
  if (block_trace_) return false;  // Trace::blocks: one thread appends to it
  if (team_.size() < 2 || groups < 2) return false;
  if (group_split_ >= 0) return group_split_ == 1;
  return groups % team_.size() == 0 && set_ != &blocks::generic_set();
}

// x [count * branches * N][4L]: each candidate's branch rows [history;
// current; futures]. The current token's preproj is cached per plan
// (b.current_preproj) and each candidate's futures', the same in both branches,
// computed once per call; with `recompute_` every row is computed as is.
void DiffusionPipeline::denoise_dfp(int count, int branches, const float* x, const int* rowt, float* out) {
  const Config& c = c_;
  Buffers& b = *d_;
  const int D = c.hidden_dim, N = c.dfp_tokens(), G = count * branches, M = G * N, tok = c.token_dim();
  const int NH = c.history_chunks(), NF = c.future_chunks();
  float* h = b.tokens_h.data();
  if (recompute_) {
    set_->preproj({&w_.preproj, M, x, b.preproj_hidden.data(), h, &team_});
  } else {
    // Rows [history of each group; futures of each candidate], then assembled.
    float* px = b.preproj_in.data();
    const std::size_t fut0 = std::size_t(G) * NH * tok;
    for (int g = 0; g < G; ++g)
      std::memcpy(px + std::size_t(g) * NH * tok, x + std::size_t(g) * N * tok, sizeof(float) * NH * tok);
    for (int k = 0; k < count; ++k)
      std::memcpy(px + fut0 + std::size_t(k) * NF * tok, x + (std::size_t(k) * branches * N + NH + 1) * tok,
                  sizeof(float) * NF * tok);
    const int P = G * NH + count * NF;
    float* hp = b.preproj_out.data();
    set_->preproj({&w_.preproj, P, px, b.preproj_hidden.data(), hp, &team_});
    for (int g = 0; g < G; ++g) {
      const int k = g / branches;
      for (int i = 0; i < N; ++i) {
        const float* src = i < NH ? hp + std::size_t(g * NH + i) * D
                           : i == NH ? b.current_preproj.data()
                                     : hp + std::size_t(G * NH + k * NF + i - NH - 1) * D;
        std::memcpy(h + std::size_t(g * N + i) * D, src, sizeof(float) * D);
      }
    }
  }
  for (int i = 0; i < M; ++i) {
    const float* e = w_.token_embedding + std::size_t(i % N) * D;
    float* hi = h + std::size_t(i) * D;
    for (int d = 0; d < D; ++d) hi[d] += e[d];
  }
  if (by_group(G)) {
    team_.split(G, 1, long(M) * 16 * D * D * c.decoder_depth, [&](int g0, int g1, int member) {
      blocks_on_rows(g0 * N, (g1 - g0) * N, rowt, out, *solo_[std::size_t(member)], member);
    });
    return;
  }
  blocks_on_rows(0, M, rowt, out, team_, 0);
}

// x [count * P][(1+F)*4], one time for every token: table row `tidx` broadcast.
void DiffusionPipeline::denoise_dp(int count, const float* x, int tidx, float* out) {
  const Config& c = c_;
  Buffers& b = *d_;
  const int D = c.hidden_dim, P = c.dp_agents(), M = count * P;
  float* h = b.tokens_h.data();
  set_->preproj({&w_.preproj, M, x, b.preproj_hidden.data(), h, &team_});
  for (int i = 0; i < M; ++i) {
    const float* e = w_.token_embedding + std::size_t(i % P == 0 ? 0 : 1) * D;
    float* hi = h + std::size_t(i) * D;
    for (int d = 0; d < D; ++d) hi[d] += e[d];
  }
  int* rowt = b.rowt.data();
  for (int r = 0; r < M; ++r) rowt[r] = tidx;
  for (int k = 1; k < count; ++k) std::memcpy(b.dmask.data() + std::size_t(k) * P, b.dmask.data(), std::size_t(P));
  if (by_group(count)) {
    team_.split(count, 1, long(M) * 24 * D * D * c.decoder_depth, [&](int k0, int k1, int member) {
      blocks_on_rows(k0 * P, (k1 - k0) * P, rowt, out, *solo_[std::size_t(member)], member);
    });
    return;
  }
  blocks_on_rows(0, M, rowt, out, team_, 0);
}

}  // namespace dfp
