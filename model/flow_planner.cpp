#include "model/flow_planner.h"

#include "model/spec_list.h"

namespace dfp {

using Specs = detail::SpecList;

std::vector<TensorSpec> fp_expected_tensors(const Config& c) {
  Specs s;
  const int D = c.hidden_dim, E = c.encoder_dim, heads = c.num_heads, I = (D / heads) * heads;
  const int K = c.fp_chunks(), N = c.fp_tokens(), out = c.token_dim();
  const Config::MixerDims ag = c.agent_mixer(), ln = c.lane_mixer(), rt = c.route_mixer();
  const std::string M = "model_encoder.";
  const std::string a = M + "neighbor_encoder.";
  s.linear(a + "type_emb.", 3, ag.channels);
  s.mlp(a + "channel_pre_project.", 9, ag.channels, ag.channels);
  s.mlp(a + "token_pre_project.", c.time_len, ag.tokens, ag.tokens);
  for (int i = 0; i < ag.depth; ++i) s.mixer(a + "blocks." + std::to_string(i) + ".", ag.tokens, ag.channels, true);
  s.norm(a + "norm.", ag.channels);
  s.mlp(a + "emb_project.", ag.channels, E, E);
  s.mlp(M + "static_encoder.projection.", kStaticFeatures, E, E);
  const std::string l = M + "lane_encoder.";
  s.linear(l + "speed_limit_emb.", 1, ln.channels);
  s.add(l + "unknown_speed_emb.weight", {1, ln.channels});
  s.linear(l + "traffic_emb.", 4, ln.channels);
  s.mlp(l + "channel_pre_project.", 8, ln.channels, ln.channels);
  s.mlp(l + "token_pre_project.", c.lane_len, ln.tokens, ln.tokens);
  for (int i = 0; i < ln.depth; ++i) s.mixer(l + "blocks." + std::to_string(i) + ".", ln.tokens, ln.channels, true);
  s.norm(l + "norm.", ln.channels);
  s.mlp(l + "emb_project.", ln.channels, E, E);
  const std::string r = M + "route_encoder.";
  s.mlp(r + "channel_pre_project.", 4, rt.channels, rt.channels);
  s.mlp(r + "token_pre_project.", c.route_num * c.route_len, rt.tokens, rt.tokens);
  s.mixer(r + "Mixer.", rt.tokens, rt.channels, true);
  s.norm(r + "norm.", rt.channels);
  s.mlp(r + "emb_project.", rt.channels, D, D);
  s.linear(M + "pos_emb.", 7, E);

  const std::string T = "model_decoder.";
  s.add(T + "action_pe", {K, D});
  const int dims[3] = {E, E, D};
  for (int b = 0; b < c.decoder_depth; ++b) {
    const std::string p = T + "dit.blocks." + std::to_string(b) + ".";
    for (int m = 0; m < 3; ++m) s.linear(p + "modalities_gate_proj." + std::to_string(m) + ".1.", D, 2 * dims[m]);
    for (int m = 0; m < 3; ++m) s.linear(p + "attn_layernorms." + std::to_string(m) + ".to_cond.1.", D, 2 * dims[m]);
    for (int m = 0; m < 3; ++m) s.linear(p + "joint_attn.in_proj." + std::to_string(m) + ".", dims[m], 3 * I, false);
    for (int m = 0; m < 3; ++m) s.linear(p + "joint_attn.out_proj." + std::to_string(m) + ".", I, dims[m], false);
    s.linear(p + "joint_attn.gen_taus.", I, N * heads);
    for (int m = 0; m < 3; ++m) s.linear(p + "ff_layernorms." + std::to_string(m) + ".to_cond.1.", D, 2 * dims[m]);
    for (int m = 0; m < 3; ++m) {
      const std::string f = p + "feedforwards." + std::to_string(m) + ".ffn.";
      s.linear(f + "0.", dims[m], 4 * dims[m]);
      s.linear(f + "3.", 4 * dims[m], dims[m]);
    }
  }
  for (int m = 0; m < 3; ++m) s.add(T + "dit.norms." + std::to_string(m) + ".g", {dims[m]});
  const std::string pf = T + "post_fusion.";
  s.norm(pf + "attend.norm1.", D);
  s.add(pf + "attend.attn.in_proj_weight", {3 * D, D});
  s.add(pf + "attend.attn.in_proj_bias", {3 * D});
  s.linear(pf + "attend.attn.out_proj.", D, D);
  s.norm(pf + "attend.norm2.", D);
  s.mlp(pf + "attend.mlp.", D, 4 * D, D);
  s.mlp(pf + "mlp.", D, kFpPoolHidden, D);
  s.norm(pf + "norm.", D);
  s.linear(T + "t_embedder.mlp.0.", kTimeFeatures, D);
  s.linear(T + "t_embedder.mlp.2.", D, D);
  s.mlp(T + "preproj.", out, kFpPreprojHidden, D);
  const std::string f = T + "final_layer.";
  s.norm(f + "norm_final.", D);
  s.norm(f + "proj.0.", D);
  s.linear(f + "proj.1.", D, 4 * D);
  s.norm(f + "proj.3.", 4 * D);
  s.linear(f + "proj.4.", 4 * D, out);
  s.linear(f + "adaLN_modulation.1.", D, 2 * D);
  s.add(T + "cfg_embedding.weight", {2, D});
  if (E != D) {
    s.linear(T + "agents_in_proj.", E, D);
    s.linear(T + "lane_in_proj.", E, D);
  }
  return s.v;
}

}  // namespace dfp
