// DFP's and DP's normalisation (MODEL.md section 2) and encoder (section 3):
// the sub-encoders (runtime/core/scene_encoder.cpp), the fusion blocks into
// C, the route's r; once per plan.
#include <cmath>
#include <cstring>

#include "runtime/diffusion/pipeline.h"
#include "runtime/core/session_util.h"

namespace dfp {

using session_util::any_nonzero;

void DiffusionPipeline::normalise(const Scene& scene) {
  const Config& c = c_;
  Buffers& b = *d_;
  session_util::normalise_observation(scene, c, "ego_current_state", b.ego.data(), kEgoFeatures, true);
  normalise_inputs(scene, true);
  if (c.arch == Arch::dfp) {
    // History and current point through the ego state normaliser, from the raw values.
    const SceneArray* past = scene.find("ego_agent_past");
    const int pf = int(past->shape[1]);
    const Normalizer& s = c.state_normalizer[0];
    for (int i = 0; i < c.history_len; ++i) {
      const float* row = past->data.data() + std::size_t(c.time_len - 1 - c.history_len + i) * pf;
      for (int f = 0; f < 4; ++f) b.hist.data()[i * 4 + f] = (row[f] - s.mean[std::size_t(f)]) / s.std[std::size_t(f)];
    }
    const float* cur = scene.find("ego_current_state")->data.data();
    for (int f = 0; f < 4; ++f) b.cur.data()[f] = (cur[f] - s.mean[std::size_t(f)]) / s.std[std::size_t(f)];
  } else {
    // DP: current states from the observation-normalised inputs.
    const int P = c.dp_agents(), T = c.time_len;
    for (int f = 0; f < 4; ++f) b.cur.data()[f] = b.ego.data()[f];
    for (int p = 1; p < P; ++p) {
      const float* row = b.agents.data() + (std::size_t(p - 1) * T + (T - 1)) * kAgentFeatures;
      for (int f = 0; f < 4; ++f) b.cur.data()[p * 4 + f] = row[f];
      b.dmask[std::size_t(p)] = !any_nonzero(row, 4);
    }
    b.dmask[0] = 0;
  }
}

void DiffusionPipeline::run_encoder() {
  scene_tokens();
  fusion();
  route();
  if (block_trace_) trace_block("route.r", d_->r.data(), std::size_t(c_.hidden_dim));
}

// Fusion: + pos_emb on valid tokens, the self-attention blocks, the norm.
void DiffusionPipeline::fusion() {
  const Config& c = c_;
  Buffers& b = *d_;
  const int D = c.hidden_dim, Nc = c.context_tokens();
  float* tokens = b.tokens.data();
  add_pos_emb();
  b.mask = b.invalid;
  b.mask[0] = 0;
  for (std::size_t i = 0; i < w_.fusion.size(); ++i) {
    set_->fusion_block({&w_.fusion[i], &dims_, Nc, tokens, b.mask.data(), b.fusion_qkv.data(), b.fusion_attn_out.data(),
                        b.fusion_hidden.data(), b.scratch_ptrs.data(), &team_});
    if (block_trace_) trace_block("encoder.fusion." + std::to_string(i), tokens, std::size_t(Nc) * D);
  }
  layernorm(Nc, tokens, D, w_.fusion_norm, b.C.data(), D);
  if (block_trace_) trace_block("encoder.C", b.C.data(), std::size_t(Nc) * D);
}

}  // namespace dfp
