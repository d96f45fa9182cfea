// Flow Planner's encoder (FLOW_PLANNER.md 3): the observations normalised
// (or raw, for checkpoints before upstream 5e8a46e), DP's sub-encoders at
// width E with pos_emb on valid tokens and no fusion, the route condition r,
// the token distances; once per plan for each CFG branch (the unconditional
// scene drops the nearest neighbours, or every lane, before normalisation).
#include <chrono>
#include <cmath>
#include <cstring>

#include "runtime/flow/pipeline.h"
#include "runtime/core/session_util.h"

namespace dfp {

using session_util::any_nonzero;
using session_util::ms_since;

// The scene's keys into the encoder's buffers, normalised as MODEL.md 2
// says (padding rows stay zero) unless the checkpoint saw raw observations.
void FlowPipeline::normalise(const Scene& scene) {
  const Config& c = c_;
  normalise_inputs(scene, c.sampler.obs_normalized);
}

// The context tokens of one branch from the normalised buffers, the key
// masks and the token distances (locations in the encoder's units; padding
// at (0, 0), every chunk token at (-0.5, 0)). Branch 0 runs the
// sub-encoders and adds pos_emb on the valid tokens. Branch 1 (the
// unconditional scene) differs from it only in the tokens
// [drop0, drop0 + drops), whose rows the caller zeroed in the normalised
// buffers: every sub-encoder encodes each item on its own (and a GEMM row's
// bits do not depend on the other rows), so its context is branch 0's with
// those tokens made padding (zero rows, invalid), which is what encoding
// the zeroed items gives — without encoding the scene a second time.
void FlowPipeline::branch_context(int branch, int drop0, int drops) {
  const Config& c = c_;
  SceneBuffers& b = *b_;
  FlowBuffers& f = *f_;
  FlowBuffers::Branch& br = f.br[branch];
  const int E = c.encoder_dim, Nc = c.context_tokens(), N = c.fp_tokens(), T = c.time_len, LL = c.lane_len;
  if (branch == 0) {
    scene_tokens();
    add_pos_emb();
    std::memcpy(br.ctx.data(), b.tokens.data(), sizeof(float) * std::size_t(Nc) * E);
  } else {
    std::memcpy(br.ctx.data(), f.br[0].ctx.data(), sizeof(float) * std::size_t(Nc) * E);
    std::memset(br.ctx.data() + std::size_t(drop0) * E, 0, sizeof(float) * std::size_t(drops) * E);
    std::fill_n(b.invalid.begin() + drop0, drops, std::uint8_t(1));
  }
  for (int i = 0; i < N; ++i) {
    const bool context = i < Nc;
    br.mask[std::size_t(i)] = context && b.invalid[std::size_t(i)];
    br.post[std::size_t(i)] = context && !b.invalid[std::size_t(i)];  // PostFusion ignores the valid context
  }
  // Token locations.
  std::vector<float>& loc = f.loc;
  for (int i = 0; i < c.agent_num; ++i) {
    const float* last = b.agents.data() + (std::size_t(i) * T + std::size_t(T - 1)) * kAgentFeatures;
    loc[std::size_t(i) * 2] = last[0], loc[std::size_t(i) * 2 + 1] = last[1];
  }
  for (int i = 0; i < c.static_objects_num; ++i) {
    const float* o = b.statics.data() + std::size_t(i) * kStaticFeatures;
    const std::size_t at = std::size_t(c.agent_num + i) * 2;
    loc[at] = o[0], loc[at + 1] = o[1];
  }
  for (int l = 0; l < c.lane_num; ++l) {
    const float* mid = b.lanes.data() + (std::size_t(l) * LL + std::size_t(LL / 2)) * kLaneFeatures;
    const std::size_t at = std::size_t(c.agent_num + c.static_objects_num + l) * 2;
    loc[at] = mid[0], loc[at + 1] = mid[1];
  }
  for (int j = Nc; j < N; ++j) loc[std::size_t(j) * 2] = -0.5f, loc[std::size_t(j) * 2 + 1] = 0.0f;
  float* dist = br.dist.data();
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) {
      const double dx = double(loc[std::size_t(i) * 2]) - double(loc[std::size_t(j) * 2]);
      const double dy = double(loc[std::size_t(i) * 2 + 1]) - double(loc[std::size_t(j) * 2 + 1]);
      dist[std::size_t(i) * N + j] = float(std::sqrt(dx * dx + dy * dy));
    }
}

void FlowPipeline::encode(const Scene& scene, const PlanOptions& opt) {
  const Config& c = c_;
  SceneBuffers& b = *b_;
  PhaseTimes* prof = opt.profile;
  auto t = begin_encode(scene, opt);
  route();
  branch_context(0, 0, 0);
  // The unconditional scene: the nearest neighbours' rows (or every lane)
  // zeroed before normalisation, which leaves them zero: padding.
  if (c.sampler.cfg_drop == CfgDrop::neighbors) {
    const int drop = std::min(c.sampler.cfg_neighbor_num, c.agent_num);
    std::memset(b.agents.data(), 0, sizeof(float) * std::size_t(drop) * c.time_len * kAgentFeatures);
    branch_context(1, 0, drop);
  } else {
    std::memset(b.lanes.data(), 0, sizeof(float) * std::size_t(c.lane_num) * c.lane_len * kLaneFeatures);
    branch_context(1, c.agent_num + c.static_objects_num, c.lane_num);
  }
  if (prof) prof->encoder = ms_since(t);
  if (Trace* trace = opt.trace) {
    const std::size_t ctx = std::size_t(c.context_tokens()) * c.encoder_dim;
    const std::size_t NN = std::size_t(c.fp_tokens()) * c.fp_tokens();
    trace->C.assign(f_->br[0].ctx.data(), f_->br[0].ctx.data() + ctx);
    trace->C_uncond.assign(f_->br[1].ctx.data(), f_->br[1].ctx.data() + ctx);
    trace->dist.assign(f_->br[0].dist.data(), f_->br[0].dist.data() + NN);
    trace->dist_uncond.assign(f_->br[1].dist.data(), f_->br[1].dist.data() + NN);
    trace->token_invalid.assign(f_->br[0].mask.begin(), f_->br[0].mask.begin() + c.context_tokens());
    trace->token_invalid_uncond.assign(f_->br[1].mask.begin(), f_->br[1].mask.begin() + c.context_tokens());
    trace->r.assign(b.r.data(), b.r.data() + c.hidden_dim);
    trace_block("encoder.C", f_->br[0].ctx.data(), ctx);
    trace_block("route.r", b.r.data(), std::size_t(c.hidden_dim));
  }
  if (prof) prof->caches = ms_since(t);
  encoded_ = true;
}

}  // namespace dfp
