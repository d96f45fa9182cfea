#include "model/graph.h"

#include <algorithm>
#include <map>

#include <dfp/error.h>

namespace dfp {

const char* stage_name(Stage s) {
  static const char* n[] = {"agent_encoder", "static_encoder", "lane_encoder", "fusion",
                            "route_encoder", "time_embedding", "denoiser"};
  return n[int(s)];
}
const char* block_kind_name(BlockKind k) {
  static const char* n[] = {"Mlp",        "Linear",     "LayerNorm",        "MixerBlock",
                            "SelfAttentionBlock", "DfpDitBlock", "DpDitBlock", "FinalLayer",
                            "TimestepEmbedder",   "Embedding",   "MmditBlock", "RmsNorm"};
  return n[int(k)];
}
const char* op_kind_name(OpKind k) {
  static const char* n[] = {"Linear", "Mlp", "LayerNorm", "Modulate", "Attention", "Gelu", "GeluTanh", "Silu",
                            "Residual", "GatedResidual", "Transpose", "MeanTokens", "Add", "Embedding",
                            "TimestepFeatures", "RmsNorm", "JointAttention"};
  return n[int(k)];
}

const char* role_name(Role r) {
  static const char* n[] = {"channel_pre_project", "token_pre_project", "mixer",       "type_emb",
                            "speed_limit_emb",     "unknown_speed_emb", "traffic_emb", "norm",
                            "emb_project",         "projection",        "pos_emb",     "fusion_block",
                            "fusion_norm",         "t_embedder",        "preproj",     "token_embedding",
                            "dit_block",           "final_layer",       "mmdit_block", "rms_norm",
                            "modality_in_proj",    "post_fusion",       "pooled_norm", "pooled_mlp",
                            "cfg_embedding",       "action_embedding"};
  return n[int(r)];
}

namespace {

using O = OpKind;
using Tensors = std::vector<TensorSpec>;

// The tensors of PyTorch's layers, named relative to `p` (the op's module).
// A Linear(in, out)'s weight is [out, in]; bias nullptr: one without a bias.
Tensors linear_tensors(const std::string& p, int in, int out, const char* weight = "weight",
                       const char* bias = "bias") {
  Tensors t{{p + weight, {out, in}}};
  if (bias) t.push_back({p + bias, {out}});
  return t;
}
// An Mlp's two Linears: timm's fc1/fc2, or a Sequential's indices.
Tensors mlp_tensors(const std::string& p, int in, int hidden, int out, const char* l1 = "fc1.",
                    const char* l2 = "fc2.") {
  Tensors t = linear_tensors(p + l1, in, hidden);
  for (TensorSpec& s : linear_tensors(p + l2, hidden, out)) t.push_back(std::move(s));
  return t;
}

// The ops that read weights (the others: {kind, "", dims}).
OpDesc linear_op(const std::string& p, int in, int out, const char* bias = "bias") {
  return {O::linear, p, {in, out}, linear_tensors(p, in, out, "weight", bias)};
}
OpDesc norm_op(const std::string& p, int n) {
  return {O::layer_norm, p, {n}, {{p + "weight", {n}}, {p + "bias", {n}}}};
}
OpDesc mlp_op(const std::string& p, int in, int hidden, int out) {
  return {O::mlp, p, {in, hidden, out}, mlp_tensors(p, in, hidden, out)};
}
// An nn.Embedding's weight (param ""), or a tensor of the block's module itself
// named by param (Flow Planner's action_pe buffer).
OpDesc embedding_op(const std::string& param, int rows, int width) {
  return {O::embedding, param, {rows, width}, {{param.empty() ? "weight" : param, {rows, width}}}};
}

struct Builder {
  std::vector<BlockDesc> g;
  std::vector<ModuleOrder> registration;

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
  void registers(std::string module, std::vector<std::string> children) {
    registration.push_back({std::move(module), std::move(children)});
  }
  void mlp(std::string name, Stage st, Role r, std::string prefix, int tokens, int in, int hidden, int out,
           Activation act) {
    auto& b = block(std::move(name), st, BlockKind::mlp, r, std::move(prefix));
    b.tokens = tokens, b.width = in, b.hidden = hidden, b.out = out, b.activation = act;
    b.ops = {linear_op("fc1.", in, hidden), {act == Activation::gelu_tanh ? O::gelu_tanh : O::gelu, "", {hidden}},
             linear_op("fc2.", hidden, out)};
  }
  void linear(std::string name, Stage st, Role r, std::string prefix, int tokens, int in, int out) {
    auto& b = block(std::move(name), st, BlockKind::linear, r, std::move(prefix));
    b.tokens = tokens, b.width = in, b.out = out;
    b.ops = {linear_op("", in, out)};
  }
  void norm(std::string name, Stage st, Role r, std::string prefix, int tokens, int width) {
    auto& b = block(std::move(name), st, BlockKind::layer_norm, r, std::move(prefix));
    b.tokens = tokens, b.width = width, b.out = width;
    b.ops = {norm_op("", width)};
  }
  void embedding(std::string name, Stage st, Role r, std::string prefix, int tokens, const std::string& param,
                 int rows, int width) {
    auto& e = block(std::move(name), st, BlockKind::embedding, r, std::move(prefix));
    e.tokens = tokens, e.width = width, e.out = width;
    e.ops = {embedding_op(param, rows, width)};
  }
  void mixer(std::string name, Stage st, std::string prefix, int index, int tokens, int channels) {
    auto& b = block(std::move(name), st, BlockKind::mixer, Role::mixer, std::move(prefix), index);
    b.tokens = tokens, b.width = channels, b.hidden = channels, b.out = channels, b.activation = Activation::gelu;
    b.ops = {norm_op("norm1.", channels), {O::transpose, "", {tokens, channels}},
             mlp_op("tokens_mlp.", tokens, tokens, tokens), {O::transpose, "", {channels, tokens}},
             {O::residual, "", {tokens, channels}}, norm_op("norm2.", channels),
             mlp_op("channels_mlp.", channels, channels, channels), {O::residual, "", {tokens, channels}}};
  }
  // Encoder of agents or lanes: per step features -> channel MLP -> token MLP -> mixers -> pooled.
  void mixer_encoder(Stage st, const std::string& who, const std::string& p, int steps, int features,
                     MixerDims m, int D) {
    const int Ch = m.channels, Tk = m.tokens;
    mlp(who + ".channel_pre_project", st, Role::channel_pre_project, p + "channel_pre_project.", steps, features, Ch,
        Ch, Activation::gelu);
    mlp(who + ".token_pre_project", st, Role::token_pre_project, p + "token_pre_project.", Ch, steps, Tk, Tk,
        Activation::gelu);
    for (int i = 0; i < m.depth; ++i)
      mixer(who + ".mixer." + std::to_string(i), st, p + "blocks." + std::to_string(i) + ".", i, Tk, Ch);
    if (st == Stage::agent_encoder) {
      linear(who + ".type_emb", st, Role::type_emb, p + "type_emb.", 1, 3, Ch);
    } else {
      linear(who + ".speed_limit_emb", st, Role::speed_limit_emb, p + "speed_limit_emb.", 1, 1, Ch);
      embedding(who + ".unknown_speed_emb", st, Role::unknown_speed_emb, p + "unknown_speed_emb.", 1, "", 1, Ch);
      linear(who + ".traffic_emb", st, Role::traffic_emb, p + "traffic_emb.", 1, 4, Ch);
    }
    norm(who + ".norm", st, Role::norm, p + "norm.", 1, Ch);
    mlp(who + ".emb_project", st, Role::emb_project, p + "emb_project.", 1, Ch, D, D, Activation::gelu);
  }
  // The route encoder: its points as one item, one mixer block named Mixer.
  void route_encoder(const std::string& R, int route_points, MixerDims m, int D) {
    mlp("route.channel_pre_project", Stage::route_encoder, Role::channel_pre_project, R + "channel_pre_project.",
        route_points, 4, m.channels, m.channels, Activation::gelu);
    mlp("route.token_pre_project", Stage::route_encoder, Role::token_pre_project, R + "token_pre_project.", m.channels,
        route_points, m.tokens, m.tokens, Activation::gelu);
    mixer("route.mixer", Stage::route_encoder, R + "Mixer.", 0, m.tokens, m.channels);
    norm("route.norm", Stage::route_encoder, Role::norm, R + "norm.", 1, m.channels);
    mlp("route.emb_project", Stage::route_encoder, Role::emb_project, R + "emb_project.", 1, m.channels, D, D,
        Activation::gelu);
  }
  void t_embedder(const std::string& p, int D, int period) {
    auto& t = block("time.t_embedder", Stage::time_embedding, BlockKind::timestep_embedder, Role::t_embedder, p);
    t.width = kTimeFeatures, t.hidden = D, t.out = D, t.activation = Activation::silu;
    // DFP and DP: the period 10000 of DP's embedder is implied; Flow Planner's is named.
    std::vector<int> features{kTimeFeatures};
    if (period != 10000) features.push_back(period);
    t.ops = {{O::timestep_features, "", features}, linear_op("mlp.0.", kTimeFeatures, D),
             {O::silu, "", {D}}, linear_op("mlp.2.", D, D), {O::add, "", {D}}};
  }
  void final_layer(const std::string& p, int tokens, int D, int out) {
    auto& f = block("denoiser.final_layer", Stage::denoiser, BlockKind::final_layer, Role::final_layer, p);
    f.tokens = tokens, f.width = D, f.hidden = 4 * D, f.out = out, f.activation = Activation::gelu_tanh;
    f.ops = {{O::silu, "", {D}},
             linear_op("adaLN_modulation.1.", D, 2 * D),
             norm_op("norm_final.", D),
             {O::modulate, "", {D}},
             norm_op("proj.0.", D),
             linear_op("proj.1.", D, 4 * D),
             {O::gelu_tanh, "", {4 * D}},
             norm_op("proj.3.", 4 * D),
             linear_op("proj.4.", 4 * D, out)};
  }
  // DP's SelfAttentionBlock: x += attn(norm1 x, x, x, mask); x += mlp(norm2 x).
  BlockDesc& self_attention(std::string name, Stage st, Role r, std::string prefix, int index, int n, int D,
                            int heads) {
    auto& blk = block(std::move(name), st, BlockKind::self_attention, r, std::move(prefix), index);
    blk.tokens = n, blk.width = D, blk.hidden = 4 * D, blk.out = D, blk.heads = heads;
    blk.activation = Activation::gelu;
    blk.ops.push_back(norm_op("norm1.", D));
    mha_ops(blk.ops, "attn.", n, n, D, heads);
    blk.ops.push_back({O::residual, "", {n, D}});
    blk.ops.push_back(norm_op("norm2.", D));
    blk.ops.push_back(mlp_op("mlp.", D, 4 * D, D));
    blk.ops.push_back({O::residual, "", {n, D}});
    return blk;
  }
  // nn.MultiheadAttention: in_proj_weight [3D, D] and in_proj_bias, then out_proj.
  void mha_ops(std::vector<OpDesc>& ops, const std::string& p, int q, int k, int D, int heads) {
    ops.push_back(
        {O::linear, p + "in_proj", {D, 3 * D}, linear_tensors(p, D, 3 * D, "in_proj_weight", "in_proj_bias")});
    ops.push_back({O::attention, "", {q, k, D, heads}});
    ops.push_back(linear_op(p + "out_proj.", D, D));
  }
};

// DFP and DP (MODEL.md 3-4): the encoder's agents, static objects, lanes and
// fusion; the denoiser's route encoder, time embedding, DiT blocks and final layer.
void build_diffusion_planner_graph(const Config& c, Builder& b) {
  const int D = c.hidden_dim, Nc = c.context_tokens();
  const std::string E = "encoder.encoder.";
  b.mixer_encoder(Stage::agent_encoder, "agents", E + "neighbor_encoder.", c.time_len, 9, agent_mixer(c), D);
  b.mlp("static.projection", Stage::static_encoder, Role::projection, E + "static_encoder.projection.",
        c.static_objects_num, kStaticFeatures, D, D, Activation::gelu);
  b.mixer_encoder(Stage::lane_encoder, "lanes", E + "lane_encoder.", c.lane_len, 8, lane_mixer(c), D);
  b.linear("fusion.pos_emb", Stage::fusion, Role::pos_emb, E + "pos_emb.", Nc, 7, D);
  for (int i = 0; i < c.encoder_depth; ++i)
    b.self_attention("fusion.block." + std::to_string(i), Stage::fusion, Role::fusion_block,
                     E + "fusion.blocks." + std::to_string(i) + ".", i, Nc, D, c.num_heads);
  b.norm("fusion.norm", Stage::fusion, Role::fusion_norm, E + "fusion.norm.", Nc, D);

  const std::string T = "decoder.decoder.dit.";
  const bool dfp = c.arch == Arch::dfp;
  const std::string embedding = dfp ? "pos_embedding" : "agent_embedding";
  // DiT.__init__ registers the time embedder after the token embedding.
  b.registers(T, {"route_encoder", "preproj", embedding, "t_embedder", "blocks", "final_layer"});
  b.route_encoder(T + "route_encoder.", c.route_num * c.route_len, route_mixer(c), D);
  b.t_embedder(T + "t_embedder.", D, 10000);
  const int tokens = c.denoiser_tokens(), tok = c.token_dim();
  b.mlp("denoiser.preproj", Stage::denoiser, Role::preproj, T + "preproj.", tokens, tok, kPreprojHidden, D,
        Activation::gelu);
  b.embedding("denoiser." + embedding, Stage::denoiser, Role::token_embedding, T + embedding + ".", tokens, "",
              dfp ? tokens : 2, D);
  for (int i = 0; i < c.decoder_depth; ++i) {
    auto& blk = b.block("denoiser.block." + std::to_string(i), Stage::denoiser,
                        dfp ? BlockKind::dfp_dit : BlockKind::dp_dit, Role::dit_block,
                        T + "blocks." + std::to_string(i) + ".", i);
    blk.tokens = tokens, blk.width = D, blk.hidden = 4 * D, blk.out = D, blk.heads = c.num_heads;
    blk.activation = Activation::gelu_tanh;
    // The block computes its modulation first and registers it last.
    if (dfp)
      b.registers(blk.prefix, {"norm1", "attn", "norm2", "cross_attn", "norm3", "mlp", "adaLN_modulation"});
    else
      b.registers(blk.prefix,
                  {"norm1", "attn", "norm2", "cross_attn", "norm3", "norm4", "mlp1", "mlp2", "adaLN_modulation"});
    auto& o = blk.ops;
    o.push_back({O::silu, "", {D}});
    o.push_back(linear_op("adaLN_modulation.1.", D, (dfp ? 9 : 6) * D));
    o.push_back(norm_op("norm1.", D));
    o.push_back({O::modulate, "", {D}});
    b.mha_ops(o, "attn.", tokens, tokens, D, c.num_heads);
    o.push_back({O::gated_residual, "", {tokens, D}});
    if (dfp) {
      o.push_back(norm_op("norm2.", D));
      o.push_back({O::modulate, "", {D}});
      b.mha_ops(o, "cross_attn.", tokens, Nc, D, c.num_heads);
      o.push_back({O::gated_residual, "", {tokens, D}});
      o.push_back(norm_op("norm3.", D));
      o.push_back({O::modulate, "", {D}});
      o.push_back(mlp_op("mlp.", D, 4 * D, D));
      o.push_back({O::gated_residual, "", {tokens, D}});
    } else {
      o.push_back(norm_op("norm2.", D));
      o.push_back({O::modulate, "", {D}});
      o.push_back(mlp_op("mlp1.", D, 4 * D, D));
      o.push_back({O::gated_residual, "", {tokens, D}});
      o.push_back(norm_op("norm3.", D));
      b.mha_ops(o, "cross_attn.", tokens, Nc, D, c.num_heads);
      o.push_back(norm_op("norm4.", D));
      o.push_back(mlp_op("mlp2.", D, 4 * D, D));
    }
  }
  b.final_layer(T + "final_layer.", tokens, D, tok);
}

// Flow Planner (FLOW_PLANNER.md 3-4): DP's sub-encoders at width E (the
// route at D), pos_emb on valid tokens, no fusion; the decoder's MMDiT
// blocks over the three modalities, RMSNorm, the in-projections, PostFusion
// and the final layer.
void build_flow_planner_graph(const Config& c, Builder& b) {
  const int D = c.hidden_dim, E = c.encoder_dim, Nc = c.context_tokens(), K = c.fp_chunks(), N = c.fp_tokens();
  const int heads = c.num_heads, tok = c.token_dim();
  const std::string M = "model_encoder.";
  // Its encoders register their embeddings first and the route before pos_emb.
  b.registers(M, {"neighbor_encoder", "static_encoder", "lane_encoder", "route_encoder", "pos_emb"});
  b.registers(M + "neighbor_encoder.",
              {"type_emb", "channel_pre_project", "token_pre_project", "blocks", "norm", "emb_project"});
  b.registers(M + "lane_encoder.", {"speed_limit_emb", "unknown_speed_emb", "traffic_emb", "channel_pre_project",
                                    "token_pre_project", "blocks", "norm", "emb_project"});
  b.mixer_encoder(Stage::agent_encoder, "agents", M + "neighbor_encoder.", c.time_len, 9, agent_mixer(c), E);
  b.mlp("static.projection", Stage::static_encoder, Role::projection, M + "static_encoder.projection.",
        c.static_objects_num, kStaticFeatures, E, E, Activation::gelu);
  b.mixer_encoder(Stage::lane_encoder, "lanes", M + "lane_encoder.", c.lane_len, 8, lane_mixer(c), E);
  b.linear("encoder.pos_emb", Stage::fusion, Role::pos_emb, M + "pos_emb.", Nc, 7, E);
  b.route_encoder(M + "route_encoder.", c.route_num * c.route_len, route_mixer(c), D);
  // Its MixerBlock registers the channels MLP before the tokens MLP.
  for (const BlockDesc& blk : b.g)
    if (blk.role == Role::mixer) b.registers(blk.prefix, {"norm1", "channels_mlp", "norm2", "tokens_mlp"});

  const std::string T = "model_decoder.";
  b.registers(T, {"action_pe", "dit", "post_fusion", "t_embedder", "preproj", "final_layer", "cfg_embedding",
                  "agents_in_proj", "lane_in_proj"});
  b.t_embedder(T + "t_embedder.", D, int(kFpTimePeriod));
  b.mlp("denoiser.preproj", Stage::denoiser, Role::preproj, T + "preproj.", K, tok, kFpPreprojHidden, D,
        Activation::gelu);
  b.embedding("denoiser.action_pe", Stage::denoiser, Role::action_embedding, T, K, "action_pe", K, D);
  b.embedding("denoiser.cfg_embedding", Stage::denoiser, Role::cfg_embedding, T + "cfg_embedding.", K, "", 2, D);
  const int dims[3] = {E, E, D};
  for (int i = 0; i < c.decoder_depth; ++i) {
    auto& blk = b.block("denoiser.mmdit." + std::to_string(i), Stage::denoiser, BlockKind::mmdit, Role::mmdit_block,
                        T + "dit.blocks." + std::to_string(i) + ".", i);
    blk.tokens = N, blk.width = D, blk.hidden = 4 * D, blk.out = D, blk.heads = heads;
    blk.activation = Activation::gelu;
    // The attention registers its in- and out-projections before gen_taus.
    b.registers(blk.prefix + "joint_attn.", {"in_proj", "out_proj", "gen_taus"});
    auto& o = blk.ops;
    // The modalities' LayerNorms have no weights; the joint projections no bias.
    for (int m = 0; m < 3; ++m) {
      const std::string s = std::to_string(m);
      o.push_back({O::silu, "", {D}});
      o.push_back(linear_op("modalities_gate_proj." + s + ".1.", D, 2 * dims[m]));
      o.push_back(linear_op("attn_layernorms." + s + ".to_cond.1.", D, 2 * dims[m]));
      o.push_back({O::layer_norm, "", {dims[m]}});
      o.push_back({O::modulate, "", {dims[m]}});
      o.push_back(linear_op("joint_attn.in_proj." + s + ".", dims[m], 3 * D, nullptr));
    }
    o.push_back(linear_op("joint_attn.gen_taus.", D, N * heads));
    o.push_back({O::joint_attention, "", {N, N, D, heads}});
    for (int m = 0; m < 3; ++m) {
      const std::string s = std::to_string(m), ffn = "feedforwards." + s + ".ffn.";
      o.push_back(linear_op("joint_attn.out_proj." + s + ".", D, dims[m], nullptr));
      o.push_back({O::gated_residual, "", {dims[m]}});
      o.push_back(linear_op("ff_layernorms." + s + ".to_cond.1.", D, 2 * dims[m]));
      o.push_back({O::layer_norm, "", {dims[m]}});
      o.push_back({O::modulate, "", {dims[m]}});
      o.push_back({O::mlp, ffn, {dims[m], 4 * dims[m], dims[m]},
                   mlp_tensors(ffn, dims[m], 4 * dims[m], dims[m], "0.", "3.")});  // a Sequential's indices
      o.push_back({O::gated_residual, "", {dims[m]}});
    }
  }
  for (int m = 0; m < 3; ++m) {
    auto& r = b.block("denoiser.rms_norm." + std::to_string(m), Stage::denoiser, BlockKind::rms_norm, Role::rms_norm,
                      T + "dit.norms." + std::to_string(m) + ".", m);
    r.tokens = m == 0 ? c.agent_num + c.static_objects_num : m == 1 ? c.lane_num : K;
    r.width = r.out = dims[m];
    r.ops = {{O::rms_norm, "", {dims[m]}, {{"g", {dims[m]}}}}};
  }
  if (E != D) {
    b.linear("denoiser.agents_in_proj", Stage::denoiser, Role::modality_in_proj, T + "agents_in_proj.",
             c.agent_num + c.static_objects_num, E, D);
    b.linear("denoiser.lane_in_proj", Stage::denoiser, Role::modality_in_proj, T + "lane_in_proj.", c.lane_num, E, D);
    b.g.back().index = 1;
  }
  b.registers(T + "post_fusion.", {"attend", "mlp", "norm"});
  b.self_attention("denoiser.post_fusion", Stage::denoiser, Role::post_fusion, T + "post_fusion.attend.", 0, N, D,
                   heads);
  b.norm("denoiser.post_fusion.norm", Stage::denoiser, Role::pooled_norm, T + "post_fusion.norm.", 1, D);
  b.mlp("denoiser.post_fusion.mlp", Stage::denoiser, Role::pooled_mlp, T + "post_fusion.mlp.", 1, D, kFpPoolHidden,
        D, Activation::gelu);
  b.registers(T + "final_layer.", {"norm_final", "proj", "adaLN_modulation"});
  b.final_layer(T + "final_layer.", K, D, tok);
}

}  // namespace

std::vector<BlockDesc> build_graph(const Config& c, std::vector<ModuleOrder>* registration) {
  Builder b;
  if (c.arch == Arch::fp)
    build_flow_planner_graph(c, b);
  else
    build_diffusion_planner_graph(c, b);
  if (registration) *registration = std::move(b.registration);
  return std::move(b.g);
}

// The walk: every op's tensors (full names), sorted into PyTorch's module
// tree order. A name's key is the rank of each of its dotted parts among the
// children of the module before it: the registration order where the builder
// gave one, else the order in which the graph's ops first read them (any
// child a registration does not list ranks after those it lists).
std::vector<TensorSpec> expected_tensors(const Config& c) {
  std::vector<ModuleOrder> registration;
  const std::vector<BlockDesc> g = build_graph(c, &registration);
  std::map<std::string, std::vector<std::string>, std::less<>> children;  // module path -> children by rank
  for (ModuleOrder& m : registration) children[m.module] = std::move(m.children);
  struct Entry {
    std::vector<std::size_t> key;
    std::size_t order;  // position in the walk: equal keys keep it
    TensorSpec spec;
  };
  std::vector<Entry> v;
  for (const BlockDesc& b : g)
    for (const OpDesc& op : b.ops)
      for (const TensorSpec& t : op.tensors) {
        Entry e{{}, v.size(), {b.prefix + t.name, t.shape}};
        const std::string& n = e.spec.name;
        for (std::size_t begin = 0; begin <= n.size();) {
          const std::size_t dot = std::min(n.find('.', begin), n.size());
          auto& kids = children[n.substr(0, begin)];
          const std::string part = n.substr(begin, dot - begin);
          auto it = std::find(kids.begin(), kids.end(), part);
          if (it == kids.end()) it = kids.insert(kids.end(), part);
          e.key.push_back(std::size_t(it - kids.begin()));
          begin = dot + 1;
        }
        v.push_back(std::move(e));
      }
  // std::sort on (key, order) = a stable sort without std::stable_sort's
  // temporary buffer: ASan (gcc 12) reported that buffer's nothrow new and
  // sized delete as an alloc-dealloc mismatch in a C++17 program loading a
  // model through the installed library (tools_install_embed).
  std::sort(v.begin(), v.end(),
            [](const Entry& a, const Entry& b) { return a.key != b.key ? a.key < b.key : a.order < b.order; });
  std::vector<TensorSpec> out;
  out.reserve(v.size());
  for (Entry& e : v) {
    if (!out.empty() && out.back().name == e.spec.name)
      throw Error("internal: two ops of the " + std::string(arch_name(c.arch)) + " graph read '" + e.spec.name +
                  "'");
    out.push_back(std::move(e.spec));
  }
  return out;
}

}  // namespace dfp
