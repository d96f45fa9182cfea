// The denoisers (MODEL.md sections 4 and 6) and their per-plan caches: the
// cross-attention K/V of C, the time embeddings and the adaLN modulation of
// every time of the schedule.
#include <cmath>
#include <cstring>

#include "runtime/executor.h"
#include "runtime/session_buffers.h"

namespace dfp {

// K and V of C for block `blk` (b.kv), and K^T (b.kt).
void Session::cross_kv(std::size_t blk) {
  const int D = c_.hidden_dim, Nc = c_.context_tokens(), ldkt = kernels::packed_ld(Nc);
  Buffers& b = *b_;
  linear(Nc, b.C.data(), D, w_.dit[blk].cross.in, kernels::Epilogue{}, b.kv[blk].data(), 3 * D, D, 3 * D);
  kernels::transpose(Nc, D, b.kv[blk].data() + D, 3 * D, b.kt[blk].data(), ldkt);
}

// Time embedding y = r + t_embedder(t) and SiLU(y) for `rows` times.
void Session::condition(int rows, const double* t) {
  const int D = c_.hidden_dim, half = kTimeFeatures / 2;
  Buffers& b = *b_;
  for (int i = 0; i < rows; ++i) {
    float* f = b.tfeat.data() + std::size_t(i) * kTimeFeatures;
    for (int k = 0; k < half; ++k) {
      const double arg = t[i] * std::exp(-std::log(10000.0) * k / half);
      f[k] = float(std::cos(arg));
      f[half + k] = float(std::sin(arg));
    }
  }
  kernels::Epilogue silu;
  silu.act = kernels::Act::silu;
  linear(rows, b.tfeat.data(), kTimeFeatures, w_.t_mlp0, silu, b.ttmp.data(), D, 0, D);
  linear(rows, b.ttmp.data(), D, w_.t_mlp2, kernels::Epilogue{}, b.y.data(), D, 0, D);
  for (int i = 0; i < rows; ++i) {
    float* y = b.y.data() + std::size_t(i) * D;
    float* sy = b.sy.data() + std::size_t(i) * D;
    for (int d = 0; d < D; ++d) {
      y[d] += b.r.data()[d];
      sy[d] = y[d];
    }
  }
  kernels::activate(kernels::Act::silu, rows * D, b.sy.data());
}

int Session::ada_width() const { return (c_.arch == Arch::dfp ? 9 : 6) * c_.hidden_dim; }

float* Session::block_table(std::size_t blk) {
  return b_->mtab.data() + blk * std::size_t(table_rows_) * std::size_t(ada_width());
}

// Every block's adaLN modulation and the final layer's (shift, scale) for
// `rows` conditioned times (b.sy), into the tables: one batched GEMM per
// block instead of one per denoiser call.
void Session::modulation_tables(int rows) {
  const int D = c_.hidden_dim, A = ada_width();
  for (std::size_t blk = 0; blk < w_.dit.size(); ++blk)
    linear(rows, b_->sy.data(), D, w_.dit[blk].ada, kernels::Epilogue{}, block_table(blk), A, 0, A);
  linear(rows, b_->sy.data(), D, w_.final_layer.ada, kernels::Epilogue{}, b_->ftab.data(), 2 * D, 0, 2 * D);
}

// Block `blk` on the `branches` x `tokens` rows from row r0 of every
// row-indexed buffer, split over `team`, with member `member`'s attention
// scratch first (0 for team_ itself, whose members index from there).
blocks::DitCall Session::dit_call(std::size_t blk, int r0, int branches, int tokens, const int* rowt,
                                  const std::uint8_t* key_mask, Team& team, int member) {
  Buffers& b = *b_;
  const int D = c_.hidden_dim, Nc = c_.context_tokens();
  const std::size_t R = std::size_t(r0);
  return {&w_.dit[blk], &dims_, branches, tokens, branches * tokens, b.h.data() + R * D, block_table(blk),
          ada_width(), rowt + r0, b.kv[blk].data(), b.kt[blk].data(), kernels::packed_ld(Nc), key_mask,
          b.dqkv.data() + R * 3 * D, b.dq.data() + R * D, b.do_.data() + R * D, b.dhidden.data() + R * 4 * D,
          b.gates.data() + R * 3 * D, b.scratch_ptrs.data() + member, &team};
}

// Row r's gate1, gate2, gate3 from table row rowt[r] of block `blk`, rows [r0, r0 + rows).
void Session::copy_gates(std::size_t blk, int r0, int rows, const int* rowt) {
  const int D = c_.hidden_dim, A = ada_width();
  const float* tab = block_table(blk);
  for (int r = r0; r < r0 + rows; ++r) {
    const float* row = tab + std::size_t(rowt[r]) * A;
    float* g = b_->gates.data() + std::size_t(r) * 3 * D;
    std::memcpy(g, row + 2 * D, sizeof(float) * D);
    std::memcpy(g + D, row + 5 * D, sizeof(float) * D);
    std::memcpy(g + 2 * D, row + 8 * D, sizeof(float) * D);
  }
}

// Every DFP DiT block and the final layer on rows [r0, r0 + rows) of h
// (whole branches), split over `team`; `member` (of team_) picks the
// attention scratch of a one-member team.
void Session::blocks_on_rows(int r0, int rows, const int* rowt, float* out, Team& team, int member) {
  const Config& c = c_;
  Buffers& b = *b_;
  const int D = c.hidden_dim, N = c.dfp_tokens();
  const std::size_t R = std::size_t(r0);
  for (std::size_t blk = 0; blk < w_.dit.size(); ++blk) {
    copy_gates(blk, r0, rows, rowt);
    set_->dit_block(dit_call(blk, r0, rows / N, N, rowt, nullptr, team, member));
    if (block_trace_) trace_block("denoiser.block." + std::to_string(blk), b.h.data() + R * D, std::size_t(rows) * D);
  }
  set_->final_layer({&w_.final_layer, &dims_, rows, b.h.data() + R * D, b.ftab.data(), rowt + r0,
                     b.a.data() + R * D, b.fin.data() + R * 4 * D, out + R * c.token_dim(), &team});
  if (block_trace_) trace_block("denoiser.final_layer", out + R * c.token_dim(), std::size_t(rows) * c.token_dim());
}

// DFP with both branches on a 2-member team: each member runs a whole branch
// through every block and the final layer on a one-member team, one team
// step per call instead of one per op (its rows need no other row after the
// preproj; a kernel's result per row does not depend on the rows beside it,
// so the bits are those of the column split).
// Not while Trace::blocks records (one thread appends to it).
bool Session::by_branch(int branches) const {
  return !block_trace_ && c_.arch == Arch::dfp && branches > 1 && branches == team_.size() && set_ != &blocks::generic_set();
}

// x [branches * N][4L]: branch rows [history; current; futures]. The
// current token's preproj is cached per plan (b.hcur) and the futures',
// the same in both branches, computed once per call; with `recompute_`
// every row is computed as is.
void Session::denoise_dfp(int branches, const float* x, const int* rowt, float* out) {
  const Config& c = c_;
  Buffers& b = *b_;
  const int D = c.hidden_dim, N = c.dfp_tokens(), M = branches * N, tok = c.token_dim();
  const int NH = c.history_chunks(), NF = c.future_chunks();
  float* h = b.h.data();
  if (recompute_) {
    set_->preproj({&w_.preproj, M, x, b.phid.data(), h, &team_});
  } else {
    // Rows [history of each branch; futures], then assembled.
    float* px = b.px.data();
    for (int br = 0; br < branches; ++br)
      std::memcpy(px + std::size_t(br) * NH * tok, x + std::size_t(br) * N * tok, sizeof(float) * NH * tok);
    std::memcpy(px + std::size_t(branches) * NH * tok, x + std::size_t(NH + 1) * tok, sizeof(float) * NF * tok);
    const int P = branches * NH + NF;
    float* hp = b.hp.data();
    set_->preproj({&w_.preproj, P, px, b.phid.data(), hp, &team_});
    for (int br = 0; br < branches; ++br)
      for (int i = 0; i < N; ++i) {
        const float* src = i < NH ? hp + std::size_t(br * NH + i) * D
                           : i == NH ? b.hcur.data()
                                     : hp + std::size_t(branches * NH + i - NH - 1) * D;
        std::memcpy(h + std::size_t(br * N + i) * D, src, sizeof(float) * D);
      }
  }
  for (int i = 0; i < M; ++i) {
    const float* e = w_.token_embedding + std::size_t(i % N) * D;
    float* hi = h + std::size_t(i) * D;
    for (int d = 0; d < D; ++d) hi[d] += e[d];
  }
  if (by_branch(branches)) {
    team_.split(branches, 1, long(M) * 16 * D * D * c.decoder_depth, [&](int b0, int b1, int member) {
      for (int br = b0; br < b1; ++br) blocks_on_rows(br * N, N, rowt, out, *solo_[std::size_t(member)], member);
    });
    return;
  }
  blocks_on_rows(0, M, rowt, out, team_, 0);
}

// x [P][(1+F)*4], one time for every token: table row `tidx` broadcast.
void Session::denoise_dp(const float* x, int tidx, float* out) {
  const Config& c = c_;
  Buffers& b = *b_;
  const int D = c.hidden_dim, M = c.dp_agents();
  float* h = b.h.data();
  set_->preproj({&w_.preproj, M, x, b.phid.data(), h, &team_});
  for (int i = 0; i < M; ++i) {
    const float* e = w_.token_embedding + std::size_t(i == 0 ? 0 : 1) * D;
    float* hi = h + std::size_t(i) * D;
    for (int d = 0; d < D; ++d) hi[d] += e[d];
  }
  int* rowt = b.rowt.data();
  for (int r = 0; r < M; ++r) rowt[r] = tidx;
  for (std::size_t blk = 0; blk < w_.dit.size(); ++blk) {
    set_->dit_block(dit_call(blk, 0, 1, M, rowt, b.dmask.data(), team_, 0));
    if (block_trace_) trace_block("denoiser.block." + std::to_string(blk), h, std::size_t(M) * D);
  }
  set_->final_layer({&w_.final_layer, &dims_, M, h, b.ftab.data(), rowt, b.a.data(), b.fin.data(), out, &team_});
  if (block_trace_) trace_block("denoiser.final_layer", out, std::size_t(M) * c.token_dim());
}

}  // namespace dfp
