#include "model/graph.h"

namespace dfp {

const char* stage_name(Stage s) {
  static const char* n[] = {"agent_encoder", "static_encoder", "lane_encoder", "fusion",
                            "route_encoder", "time_embedding", "denoiser"};
  return n[int(s)];
}
const char* block_kind_name(BlockKind k) {
  static const char* n[] = {"Mlp", "Linear", "LayerNorm", "MixerBlock", "SelfAttentionBlock",
                            "DfpDitBlock", "DpDitBlock", "FinalLayer", "TimestepEmbedder", "Embedding"};
  return n[int(k)];
}
const char* op_kind_name(OpKind k) {
  static const char* n[] = {"Linear", "Mlp", "LayerNorm", "Modulate", "Attention", "Gelu", "GeluTanh", "Silu",
                            "Residual", "GatedResidual", "Transpose", "MeanTokens", "Add", "Embedding",
                            "TimestepFeatures"};
  return n[int(k)];
}

const char* role_name(Role r) {
  static const char* n[] = {"channel_pre_project", "token_pre_project", "mixer",       "type_emb",
                            "speed_limit_emb",     "unknown_speed_emb", "traffic_emb", "norm",
                            "emb_project",         "projection",        "pos_emb",     "fusion_block",
                            "fusion_norm",         "t_embedder",        "preproj",     "token_embedding",
                            "dit_block",           "final_layer"};
  return n[int(r)];
}

namespace {

using O = OpKind;

struct Builder {
  std::vector<BlockDesc> g;

  BlockDesc& block(std::string name, Stage st, BlockKind k, Role r, std::string prefix, int index = 0) {
    BlockDesc b;
    b.name = std::move(name);
    b.stage = st;
    b.kind = k;
    b.role = r;
    b.index = index;
    b.prefix = std::move(prefix);
    g.push_back(std::move(b));
    return g.back();
  }
  void mlp(std::string name, Stage st, Role r, std::string prefix, int tokens, int in, int hidden, int out,
           Activation act) {
    auto& b = block(std::move(name), st, BlockKind::mlp, r, std::move(prefix));
    b.tokens = tokens, b.width = in, b.hidden = hidden, b.out = out, b.activation = act;
    b.ops = {{O::linear, "fc1.", {in, hidden}},
             {act == Activation::gelu_tanh ? O::gelu_tanh : O::gelu, "", {hidden}},
             {O::linear, "fc2.", {hidden, out}}};
  }
  void linear(std::string name, Stage st, Role r, std::string prefix, int tokens, int in, int out) {
    auto& b = block(std::move(name), st, BlockKind::linear, r, std::move(prefix));
    b.tokens = tokens, b.width = in, b.out = out;
    b.ops = {{O::linear, "", {in, out}}};
  }
  void norm(std::string name, Stage st, Role r, std::string prefix, int tokens, int width) {
    auto& b = block(std::move(name), st, BlockKind::layer_norm, r, std::move(prefix));
    b.tokens = tokens, b.width = width, b.out = width;
    b.ops = {{O::layer_norm, "", {width}}};
  }
  void mixer(std::string name, Stage st, std::string prefix, int index, int tokens, int channels) {
    auto& b = block(std::move(name), st, BlockKind::mixer, Role::mixer, std::move(prefix), index);
    b.tokens = tokens, b.width = channels, b.hidden = channels, b.out = channels, b.activation = Activation::gelu;
    b.ops = {{O::layer_norm, "norm1.", {channels}}, {O::transpose, "", {tokens, channels}},
             {O::mlp, "tokens_mlp.", {tokens, tokens, tokens}}, {O::transpose, "", {channels, tokens}},
             {O::residual, "", {tokens, channels}}, {O::layer_norm, "norm2.", {channels}},
             {O::mlp, "channels_mlp.", {channels, channels, channels}}, {O::residual, "", {tokens, channels}}};
  }
  // Encoder of agents or lanes: per step features -> channel MLP -> token MLP -> mixers -> pooled.
  void mixer_encoder(Stage st, const std::string& who, const std::string& p, int items, int steps, int features,
                     int depth, int D) {
    mlp(who + ".channel_pre_project", st, Role::channel_pre_project, p + "channel_pre_project.", steps, features,
        kMixerChannels, kMixerChannels, Activation::gelu);
    mlp(who + ".token_pre_project", st, Role::token_pre_project, p + "token_pre_project.", kMixerChannels, steps,
        kMixerTokens, kMixerTokens, Activation::gelu);
    for (int i = 0; i < depth; ++i)
      mixer(who + ".mixer." + std::to_string(i), st, p + "blocks." + std::to_string(i) + ".", i, kMixerTokens,
            kMixerChannels);
    (void)items;
    if (st == Stage::agent_encoder) {
      linear(who + ".type_emb", st, Role::type_emb, p + "type_emb.", 1, 3, kMixerChannels);
    } else {
      linear(who + ".speed_limit_emb", st, Role::speed_limit_emb, p + "speed_limit_emb.", 1, 1, kMixerChannels);
      auto& e = block(who + ".unknown_speed_emb", st, BlockKind::embedding, Role::unknown_speed_emb,
                      p + "unknown_speed_emb.");
      e.tokens = 1, e.width = kMixerChannels, e.out = kMixerChannels;
      e.ops = {{O::embedding, "", {1, kMixerChannels}}};
      linear(who + ".traffic_emb", st, Role::traffic_emb, p + "traffic_emb.", 1, 4, kMixerChannels);
    }
    norm(who + ".norm", st, Role::norm, p + "norm.", 1, kMixerChannels);
    mlp(who + ".emb_project", st, Role::emb_project, p + "emb_project.", 1, kMixerChannels, D, D, Activation::gelu);
  }
  void mha_ops(std::vector<OpDesc>& ops, const std::string& p, int q, int k, int D, int heads) {
    ops.push_back({O::linear, p + "in_proj", {D, 3 * D}});
    ops.push_back({O::attention, "", {q, k, D, heads}});
    ops.push_back({O::linear, p + "out_proj.", {D, D}});
  }
};

}  // namespace

std::vector<BlockDesc> build_graph(const Config& c) {
  Builder b;
  const int D = c.hidden_dim, Nc = c.context_tokens();
  const std::string E = "encoder.encoder.";
  b.mixer_encoder(Stage::agent_encoder, "agents", E + "neighbor_encoder.", c.agent_num, c.time_len, 9,
                  c.encoder_depth, D);
  b.mlp("static.projection", Stage::static_encoder, Role::projection, E + "static_encoder.projection.",
        c.static_objects_num, kStaticFeatures, D, D, Activation::gelu);
  b.mixer_encoder(Stage::lane_encoder, "lanes", E + "lane_encoder.", c.lane_num, c.lane_len, 8, c.encoder_depth, D);
  b.linear("fusion.pos_emb", Stage::fusion, Role::pos_emb, E + "pos_emb.", Nc, 7, D);
  for (int i = 0; i < c.encoder_depth; ++i) {
    auto& blk = b.block("fusion.block." + std::to_string(i), Stage::fusion, BlockKind::self_attention,
                        Role::fusion_block, E + "fusion.blocks." + std::to_string(i) + ".", i);
    blk.tokens = Nc, blk.width = D, blk.hidden = 4 * D, blk.out = D, blk.heads = c.num_heads;
    blk.activation = Activation::gelu;
    blk.ops.push_back({O::layer_norm, "norm1.", {D}});
    b.mha_ops(blk.ops, "attn.", Nc, Nc, D, c.num_heads);
    blk.ops.push_back({O::residual, "", {Nc, D}});
    blk.ops.push_back({O::layer_norm, "norm2.", {D}});
    blk.ops.push_back({O::mlp, "mlp.", {D, 4 * D, D}});
    blk.ops.push_back({O::residual, "", {Nc, D}});
  }
  b.norm("fusion.norm", Stage::fusion, Role::fusion_norm, E + "fusion.norm.", Nc, D);

  const std::string T = "decoder.decoder.dit.";
  const std::string R = T + "route_encoder.";
  const int route_points = c.route_num * c.route_len;
  b.mlp("route.channel_pre_project", Stage::route_encoder, Role::channel_pre_project, R + "channel_pre_project.",
        route_points, 4, kRouteChannels, kRouteChannels, Activation::gelu);
  b.mlp("route.token_pre_project", Stage::route_encoder, Role::token_pre_project, R + "token_pre_project.",
        kRouteChannels, route_points, kRouteTokens, kRouteTokens, Activation::gelu);
  b.mixer("route.mixer", Stage::route_encoder, R + "Mixer.", 0, kRouteTokens, kRouteChannels);
  b.norm("route.norm", Stage::route_encoder, Role::norm, R + "norm.", 1, kRouteChannels);
  b.mlp("route.emb_project", Stage::route_encoder, Role::emb_project, R + "emb_project.", 1, kRouteChannels, D, D,
        Activation::gelu);

  {
    auto& t = b.block("time.t_embedder", Stage::time_embedding, BlockKind::timestep_embedder, Role::t_embedder,
                      T + "t_embedder.");
    t.width = kTimeFeatures, t.hidden = D, t.out = D, t.activation = Activation::silu;
    t.ops = {{O::timestep_features, "", {kTimeFeatures}}, {O::linear, "mlp.0.", {kTimeFeatures, D}},
             {O::silu, "", {D}}, {O::linear, "mlp.2.", {D, D}}, {O::add, "", {D}}};
  }

  const int tokens = c.denoiser_tokens(), tok = c.token_dim();
  b.mlp("denoiser.preproj", Stage::denoiser, Role::preproj, T + "preproj.", tokens, tok, kPreprojHidden, D,
        Activation::gelu);
  {
    const bool dfp = c.arch == Arch::dfp;
    auto& e = b.block(dfp ? "denoiser.pos_embedding" : "denoiser.agent_embedding", Stage::denoiser,
                      BlockKind::embedding, Role::token_embedding, T + (dfp ? "pos_embedding." : "agent_embedding."));
    e.tokens = tokens, e.width = D, e.out = D;
    e.ops = {{O::embedding, "", {dfp ? tokens : 2, D}}};
  }
  for (int i = 0; i < c.decoder_depth; ++i) {
    const bool dfp = c.arch == Arch::dfp;
    auto& blk = b.block("denoiser.block." + std::to_string(i), Stage::denoiser,
                        dfp ? BlockKind::dfp_dit : BlockKind::dp_dit, Role::dit_block,
                        T + "blocks." + std::to_string(i) + ".", i);
    blk.tokens = tokens, blk.width = D, blk.hidden = 4 * D, blk.out = D, blk.heads = c.num_heads;
    blk.activation = Activation::gelu_tanh;
    auto& o = blk.ops;
    o.push_back({O::silu, "", {D}});
    o.push_back({O::linear, "adaLN_modulation.1.", {D, (dfp ? 9 : 6) * D}});
    o.push_back({O::layer_norm, "norm1.", {D}});
    o.push_back({O::modulate, "", {D}});
    b.mha_ops(o, "attn.", tokens, tokens, D, c.num_heads);
    o.push_back({O::gated_residual, "", {tokens, D}});
    if (dfp) {
      o.push_back({O::layer_norm, "norm2.", {D}});
      o.push_back({O::modulate, "", {D}});
      b.mha_ops(o, "cross_attn.", tokens, Nc, D, c.num_heads);
      o.push_back({O::gated_residual, "", {tokens, D}});
      o.push_back({O::layer_norm, "norm3.", {D}});
      o.push_back({O::modulate, "", {D}});
      o.push_back({O::mlp, "mlp.", {D, 4 * D, D}});
      o.push_back({O::gated_residual, "", {tokens, D}});
    } else {
      o.push_back({O::layer_norm, "norm2.", {D}});
      o.push_back({O::modulate, "", {D}});
      o.push_back({O::mlp, "mlp1.", {D, 4 * D, D}});
      o.push_back({O::gated_residual, "", {tokens, D}});
      o.push_back({O::layer_norm, "norm3.", {D}});
      b.mha_ops(o, "cross_attn.", tokens, Nc, D, c.num_heads);
      o.push_back({O::layer_norm, "norm4.", {D}});
      o.push_back({O::mlp, "mlp2.", {D, 4 * D, D}});
    }
  }
  {
    auto& f = b.block("denoiser.final_layer", Stage::denoiser, BlockKind::final_layer, Role::final_layer,
                      T + "final_layer.");
    f.tokens = tokens, f.width = D, f.hidden = 4 * D, f.out = tok, f.activation = Activation::gelu_tanh;
    f.ops = {{O::silu, "", {D}},
             {O::linear, "adaLN_modulation.1.", {D, 2 * D}},
             {O::layer_norm, "norm_final.", {D}},
             {O::modulate, "", {D}},
             {O::layer_norm, "proj.0.", {D}},
             {O::linear, "proj.1.", {D, 4 * D}},
             {O::gelu_tanh, "", {4 * D}},
             {O::layer_norm, "proj.3.", {4 * D}},
             {O::linear, "proj.4.", {4 * D, tok}}};
  }
  return b.g;
}

}  // namespace dfp
