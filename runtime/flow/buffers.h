// The buffers of a Flow Planner session (FLOW_PLANNER.md), slices of the
// session's arena: per CFG branch (0 conditional, flag 1; 1 unconditional,
// flag 0) its encoded context and its decoder's working set, so that the
// two branches can run on two team members at once; the plan's tables of
// conditions and modulations; the sampler's state. Internal to runtime/flow/*.cpp.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "kernels/kernels.h"
#include "model/config.h"
#include "runtime/core/arena.h"

namespace dfp {

struct FlowBuffers {
  // Sizes.
  int D = 0, E = 0, I = 0, heads = 0, Nc = 0, K = 0, N = 0, tok = 0, n0 = 0, n1 = 0;
  int max_evals = 0;  // evaluation times per plan (2 max_steps)

  struct Branch {
    // Encoded once per plan.
    Buf ctx;                           // [Nc][E]: H0 = [agents; static], H1 = lanes
    Buf dist;                          // [N][N]
    std::vector<std::uint8_t> mask;    // [N] joint-attention keys: 1 = padding (context), trajectory 0
    std::vector<std::uint8_t> post;    // [N] PostFusion keys: 1 = a valid context token (ignored)
    // The decoder's working set.
    Buf h0, h1, h2;                    // [n0][E], [n1][E], [K][D]
    Buf qkv, qhm, taus, kt, o, hidden; // [N][3I], [N][I], [N][N heads], [I][ldN], [N][I], [N][4 max(E, D)]
    Buf t, pqkv, po, phidden;          // PostFusion: [N][D], [N][3D], [N][D], [N][4D]
    Buf pooled, pool_hidden, pool_out; // [D], [256], [D]
    Buf x, pre_hidden, fa, fhidden, x1;  // chunks [K][4L], preproj hidden [K][256], final layer, x1 prediction
    std::vector<Buf> scratch;          // per team member: N * ldN attention scores
    std::vector<float*> scratch_ptrs;
  };
  Branch br[2];
  std::vector<int> zeros;              // rowt of modalities 0, 1: every row its table row 0
  std::vector<int> chunk_rows;         // rowt of the chunks: 0 .. K-1
  std::vector<float> loc;              // [N][2] token locations

  // Per plan: the evaluation times and their conditions.
  std::vector<float> times;            // [max_evals]
  Buf temb;                            // [max_evals][D] t_embedder(t)
  Buf y_ctx, sy_ctx;                   // [max_evals][D] temb + r, SiLU of it
  Buf y_x, sy_x;                       // [max_evals][2][K][D] + action_pe[j] + cfg_embedding[flag]
  Buf tfeat, thid;                     // [max_evals][256], [max_evals][D]
  // Modulation tables: per block, [ag | fg | gamma | beta | gamma' | beta'].
  std::vector<Buf> mod_ctx[2];         // [block] -> [max_evals][6 E] of modality 0 / 1
  std::vector<Buf> mod_x;              // [block] -> [max_evals][2][K][6 D]
  Buf ftab;                            // [max_evals][2][K][2 D] final layer (shift, scale)

  // Sampler.
  Buf state, mid, v, vb[2], chunks, traj;

  void reserve(Arena& a, const Config& c, int members, int max_steps) {
    D = c.hidden_dim, E = c.encoder_dim, heads = c.num_heads, I = (D / heads) * heads;
    Nc = c.context_tokens(), K = c.fp_chunks(), N = c.fp_tokens(), tok = c.token_dim();
    n0 = c.agent_num + c.static_objects_num, n1 = c.lane_num;
    max_evals = 2 * max_steps;
    const std::size_t ldN = std::size_t(kernels::packed_ld(N)), W = std::size_t(std::max(E, D));
    const std::size_t SN = std::size_t(N), SK = std::size_t(K), SD = std::size_t(D), SE = std::size_t(E);
    const std::size_t SI = std::size_t(I), T = std::size_t(max_evals);
    for (Branch& b : br) {
      a.reserve(b.ctx, std::size_t(Nc) * SE, "fp context tokens");
      a.reserve(b.dist, SN * SN, "fp token distances");
      b.mask.assign(SN, 0);
      b.post.assign(SN, 0);
      a.reserve(b.h0, std::size_t(n0) * SE, "fp H0");
      a.reserve(b.h1, std::size_t(n1) * SE, "fp H1");
      a.reserve(b.h2, SK * SD, "fp H2");
      a.reserve(b.qkv, SN * 3 * SI, "fp qkv");
      a.reserve(b.qhm, SN * SI, "fp head-major q");
      a.reserve(b.taus, SN * SN * std::size_t(heads), "fp taus");
      a.reserve(b.kt, SI * ldN, "fp K^T");
      a.reserve(b.o, SN * SI, "fp attention output");
      a.reserve(b.hidden, SN * 4 * W, "fp ffn hidden");
      a.reserve(b.t, SN * SD, "fp PostFusion tokens");
      a.reserve(b.pqkv, SN * 3 * SD, "fp PostFusion qkv");
      a.reserve(b.po, SN * SD, "fp PostFusion attention output");
      a.reserve(b.phidden, SN * 4 * SD, "fp PostFusion mlp hidden");
      a.reserve(b.pooled, SD, "fp pooled");
      a.reserve(b.pool_hidden, kFpPoolHidden, "fp pooled mlp hidden");
      a.reserve(b.pool_out, SD, "fp pooled mlp output");
      a.reserve(b.x, SK * std::size_t(tok), "fp decoder input");
      a.reserve(b.pre_hidden, SK * kFpPreprojHidden, "fp preproj hidden");
      a.reserve(b.fa, SK * SD, "fp final layer A side");
      a.reserve(b.fhidden, SK * 4 * SD, "fp final layer hidden");
      a.reserve(b.x1, SK * std::size_t(tok), "fp x1 prediction");
      b.scratch.resize(std::size_t(members));
      for (Buf& s : b.scratch) a.reserve(s, std::max(SN * ldN, SN) + 16, "fp attention scores");
    }
    zeros.assign(std::size_t(std::max(n0, n1)), 0);
    chunk_rows.resize(SK);
    for (int j = 0; j < K; ++j) chunk_rows[std::size_t(j)] = j;
    loc.assign(2 * SN, 0.0f);
    times.assign(T, 0.0f);
    a.reserve(temb, T * SD, "fp time embeddings");
    a.reserve(y_ctx, T * SD, "fp context conditions");
    a.reserve(sy_ctx, T * SD, "fp SiLU(context conditions)");
    a.reserve(y_x, T * 2 * SK * SD, "fp chunk conditions");
    a.reserve(sy_x, T * 2 * SK * SD, "fp SiLU(chunk conditions)");
    a.reserve(tfeat, T * kTimeFeatures, "fp timestep features");
    a.reserve(thid, T * SD, "fp t_embedder hidden");
    for (auto& m : mod_ctx) {
      m.resize(std::size_t(c.decoder_depth));
      for (Buf& b : m) a.reserve(b, T * 6 * SE, "fp context modulation table");
    }
    mod_x.resize(std::size_t(c.decoder_depth));
    for (Buf& b : mod_x) a.reserve(b, T * 2 * SK * 6 * SD, "fp chunk modulation table");
    a.reserve(ftab, T * 2 * SK * 2 * SD, "fp final layer modulation table");
    const std::size_t chunk = SK * std::size_t(tok);
    a.reserve(state, chunk, "fp ODE state");
    a.reserve(mid, chunk, "fp ODE midpoint state");
    a.reserve(v, chunk, "fp velocity");
    a.reserve(vb[0], chunk, "fp conditional velocity");
    a.reserve(vb[1], chunk, "fp unconditional velocity");
    a.reserve(chunks, chunk, "fp final chunks");
    a.reserve(traj, std::size_t(c.future_len) * 4, "fp trajectory");
  }
  // After Arena::commit().
  void point() {
    for (Branch& b : br)
      for (Buf& s : b.scratch) b.scratch_ptrs.push_back(s.data());
  }
  // Row offsets of table rows: eval e's context row, its (flag, chunk) rows.
  std::size_t x_row(int e, int flag) const { return (std::size_t(e) * 2 + std::size_t(flag)) * std::size_t(K); }
};

}  // namespace dfp
