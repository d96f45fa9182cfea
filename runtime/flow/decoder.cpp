// Flow Planner's decoder x1 = f(X, t, scene, flag) (FLOW_PLANNER.md 4) and
// its per-plan caches: the time embeddings of every evaluation time of the
// grid, the conditions y_ctx = temb + r and y_x = temb + r + action_pe[j] +
// cfg_embedding[flag], and from them every block's modulation rows and the
// final layer's (shift, scale). The scene tokens change in every block, so
// the decoder runs whole per evaluation.
#include <cmath>
#include <cstring>

#include "runtime/blocks/mmdit.h"
#include "runtime/flow/pipeline.h"
#include "runtime/core/session_util.h"

namespace dfp {

// Conditions and modulation tables of evaluation slots [e0, e0 + n) at
// times f.times[e0 ..]: one batched GEMM per table over all of them.
void FlowPipeline::plan_tables(int e0, int n) {
  const Config& c = c_;
  SceneBuffers& b = *b_;
  FlowBuffers& f = *f_;
  const int D = f.D, K = f.K;
  const rt::FpDecoder& w = w_.fp;
  const std::size_t SD = std::size_t(D);
  float* tfeat = f.tfeat.data() + std::size_t(e0) * kTimeFeatures;
  for (int i = 0; i < n; ++i)
    session_util::time_features(double(f.times[std::size_t(e0 + i)]), kFpTimePeriod, kTimeFeatures,
                                tfeat + std::size_t(i) * kTimeFeatures);
  float* temb = f.temb.data() + std::size_t(e0) * SD;
  time_embedder(n, tfeat, f.thid.data() + std::size_t(e0) * SD, temb);
  for (int i = 0; i < n; ++i) {
    const int e = e0 + i;
    const float* te = temb + std::size_t(i) * SD;
    float* yc = f.y_ctx.data() + std::size_t(e) * SD;
    float* sc = f.sy_ctx.data() + std::size_t(e) * SD;
    for (int d = 0; d < D; ++d) sc[d] = yc[d] = te[d] + b.r.data()[d];
    for (int flag = 0; flag < 2; ++flag)
      for (int j = 0; j < K; ++j) {
        const std::size_t row = (f.x_row(e, flag) + std::size_t(j)) * SD;
        float* yx = f.y_x.data() + row;
        float* sx = f.sy_x.data() + row;
        const float* pe = w.action_pe + std::size_t(j) * SD;
        const float* ce = w.cfg_embedding + std::size_t(flag) * SD;
        for (int d = 0; d < D; ++d) sx[d] = yx[d] = yc[d] + pe[d] + ce[d];
      }
  }
  kernels::activate(kernels::Act::silu, n * D, f.sy_ctx.data() + std::size_t(e0) * SD);
  kernels::activate(kernels::Act::silu, n * 2 * K * D, f.sy_x.data() + f.x_row(e0, 0) * SD);
  const kernels::Epilogue none{};
  const int dims[3] = {f.E, f.E, D};
  for (std::size_t blk = 0; blk < w.blocks.size(); ++blk) {
    const rt::MmditBlock& m = w.blocks[blk];
    for (int mo = 0; mo < 3; ++mo) {
      const int wm = dims[mo], ld = 6 * wm;
      const bool x = mo == 2;
      const int rows = x ? n * 2 * K : n;
      const float* sy = x ? f.sy_x.data() + f.x_row(e0, 0) * SD : f.sy_ctx.data() + std::size_t(e0) * SD;
      float* tab = x ? f.mod_x[blk].data() + f.x_row(e0, 0) * std::size_t(ld)
                     : f.mod_ctx[mo][blk].data() + std::size_t(e0) * std::size_t(ld);
      linear(rows, sy, D, m.gate[mo], none, tab, ld, 0, 2 * wm);
      linear(rows, sy, D, m.attn_cond[mo], none, tab + 2 * wm, ld, 0, 2 * wm);
      linear(rows, sy, D, m.ff_cond[mo], none, tab + 4 * wm, ld, 0, 2 * wm);
    }
  }
  linear(n * 2 * K, f.sy_x.data() + f.x_row(e0, 0) * SD, D, w_.final_layer.ada, none,
         f.ftab.data() + f.x_row(e0, 0) * 2 * SD, 2 * D, 0, 2 * D);
  (void)c;
}

// x1 of the branches br[0 .. nb) (0 conditional, flag 1; 1 unconditional,
// flag 0) at evaluation slot e from the chunks x [K][4L], into each
// branch's x1. The blocks run from the session's kernel set (generated for
// the model's sizes when the build has them), on the schedule schedule_
// (BranchSchedule) when both branches run on a 2-member team: every step on the
// whole team doing both branches' share (runtime/blocks/mmdit.h), or a
// whole branch per member on a one-member team for the tail and final
// layer or for the whole evaluation. A kernel's result per row and column
// does not depend on which member runs it or which columns run beside it,
// so every schedule gives the same bits.
void FlowPipeline::evaluate(const int* brs, int nb, int e, const float* x) {
  FlowBuffers& f = *f_;
  const rt::FpDecoder& w = w_.fp;
  const int D = f.D, E = f.E, K = f.K, tok = f.tok;
  const blocks::KernelSet& set = *set_;
  blocks::MmditCall calls[blocks::kMaxBranches];
  blocks::FpTailCall tails[blocks::kMaxBranches];
  // The chunk tokens H2 = preproj(x): the same x for every branch, so one
  // preproj, copied.
  FlowBuffers::Branch& first = f.br[brs[0]];
  std::memcpy(first.x.data(), x, sizeof(float) * std::size_t(K) * tok);
  set.preproj(blocks::PreprojCall{&w_.preproj, K, first.x.data(), first.pre_hidden.data(), first.h2.data(), &team_});
  for (int i = 0; i < nb; ++i) {
    FlowBuffers::Branch& br = f.br[brs[i]];
    if (i > 0) std::memcpy(br.h2.data(), first.h2.data(), sizeof(float) * std::size_t(K) * D);
    std::memcpy(br.h0.data(), br.ctx.data(), sizeof(float) * std::size_t(f.n0) * E);
    std::memcpy(br.h1.data(), br.ctx.data() + std::size_t(f.n0) * E, sizeof(float) * std::size_t(f.n1) * E);
    blocks::MmditCall& call = calls[i];
    call = blocks::MmditCall{};
    call.dims = &dims_;
    call.rows[0] = f.n0, call.rows[1] = f.n1, call.rows[2] = K;
    call.width[0] = E, call.width[1] = E, call.width[2] = D;
    call.h[0] = br.h0.data(), call.h[1] = br.h1.data(), call.h[2] = br.h2.data();
    for (int m = 0; m < 2; ++m) {
      call.mod_ld[m] = 0;
      call.rowt[m] = f.zeros.data();
    }
    call.mod_ld[2] = 6 * D;
    call.rowt[2] = f.chunk_rows.data();
    call.dist = br.dist.data();
    call.key_mask = br.mask.data();
    call.qkv = br.qkv.data(), call.qhm = br.qhm.data(), call.taus = br.taus.data(), call.kt = br.kt.data();
    call.o = br.o.data(), call.hidden = br.hidden.data();
    call.attn_scratch = br.scratch_ptrs.data();
    call.team = &team_;
    blocks::FpTailCall& tail = tails[i];
    tail = blocks::FpTailCall{};
    tail.w = &w;
    tail.dims = &dims_;
    tail.rows[0] = f.n0, tail.rows[1] = f.n1, tail.rows[2] = K;
    tail.width[0] = E, tail.width[1] = E, tail.width[2] = D;
    tail.h[0] = br.h0.data(), tail.h[1] = br.h1.data(), tail.h[2] = br.h2.data();
    tail.t = br.t.data();
    tail.post_mask = br.post.data();
    tail.qkv = br.pqkv.data(), tail.o = br.po.data(), tail.hidden = br.phidden.data();
    tail.pooled = br.pooled.data(), tail.pool_hidden = br.pool_hidden.data(), tail.pool_out = br.pool_out.data();
    tail.attn_scratch = br.scratch_ptrs.data();
    tail.team = &team_;
  }
  // Every MMDiT block of calls [i0, i0 + n) on `team`: per block only the
  // weights and the modulation rows change.
  auto run_blocks = [&](int i0, int n, Team& team) {
    for (std::size_t blk = 0; blk < w.blocks.size(); ++blk) {
      for (int i = i0; i < i0 + n; ++i) {
        const int flag = brs[i] == 0 ? 1 : 0;
        blocks::MmditCall& call = calls[i];
        call.w = &w.blocks[blk];
        call.team = &team;
        for (int m = 0; m < 2; ++m) call.mod[m] = f.mod_ctx[m][blk].data() + std::size_t(e) * 6 * E;
        call.mod[2] = f.mod_x[blk].data() + f.x_row(e, flag) * 6 * std::size_t(D);
      }
      set.mmdit_block(calls + i0, n);
      if (block_trace_ && i0 == 0) {  // Trace::blocks: the first branch's three modalities
        const FlowBuffers::Branch& br = f.br[brs[0]];
        std::vector<float> all(br.h0.data(), br.h0.data() + std::size_t(f.n0) * E);
        all.insert(all.end(), br.h1.data(), br.h1.data() + std::size_t(f.n1) * E);
        all.insert(all.end(), br.h2.data(), br.h2.data() + std::size_t(K) * D);
        trace_block("decoder.block." + std::to_string(blk), all.data(), all.size());
      }
    }
  };
  // The tail and the final layer of calls [i0, i0 + n) on `team`.
  auto run_tail = [&](int i0, int n, Team& team) {
    for (int i = i0; i < i0 + n; ++i) tails[i].team = &team;
    set.fp_tail(tails + i0, n);
    for (int i = i0; i < i0 + n; ++i) {
      const int flag = brs[i] == 0 ? 1 : 0;
      FlowBuffers::Branch& br = f.br[brs[i]];
      set.final_layer(blocks::FinalCall{&w_.final_layer, &dims_, K, br.h2.data(),
                                        f.ftab.data() + f.x_row(e, flag) * 2 * std::size_t(D), f.chunk_rows.data(),
                                        br.fa.data(), br.fhidden.data(), br.x1.data(), &team});
    }
  };
  // One team step: each member runs whole branches on its one-member team.
  auto by_branch = [&](auto&& run) {
    const long work = long(nb) * f.N * 24L * D * D;
    team_.split(nb, 1, work, [&](int i0, int i1, int member) {
      for (int i = i0; i < i1; ++i) run(i, *solo_[std::size_t(member)]);
    });
  };
  // Not split while Trace::blocks records (one thread appends to it).
  const bool split = nb > 1 && nb == team_.size() && schedule_ != BranchSchedule::columns && !block_trace_;
  if (split && schedule_ == BranchSchedule::branch) {
    by_branch([&](int i, Team& solo) {
      run_blocks(i, 1, solo);
      run_tail(i, 1, solo);
    });
    return;
  }
  run_blocks(0, nb, team_);
  if (split)
    by_branch([&](int i, Team& solo) { run_tail(i, 1, solo); });
  else
    run_tail(0, nb, team_);
}

}  // namespace dfp
