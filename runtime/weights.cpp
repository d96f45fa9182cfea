#include "runtime/weights.h"

#include <cstring>
#include <string>

#include "model/graph.h"
#include "model/io/error.h"
#include "model/model_file.h"

namespace dfp {

// Binding the weights: walk the graph, pack every Linear.

namespace {

using kernels::Act;
using kernels::Epilogue;

struct Binder {
  const ModelFile& f;
  BoundWeights& w;

  const float* t(const std::string& name) { return f.tensor(name); }
  rt::Norm norm(const std::string& p) {
    const auto& info = f.tensor_info(p + "weight");
    return {info.data, t(p + "bias"), int(info.shape[0])};
  }
  rt::Lin lin(const std::string& p, const char* weight = "weight", const char* bias = "bias") {
    const auto& info = f.tensor_info(p + weight);
    const int n = int(info.shape[0]), k = int(info.shape[1]);
    AlignedFloats buf(kernels::packed_size(n, k), "packed weights");
    kernels::pack_linear(info.data, n, k, buf.data());
    rt::Lin l;
    l.p = kernels::panels(buf.data(), t(p + bias), k, n);
    w.packed.push_back(std::move(buf));
    return l;
  }
  rt::Mlp mlp(const std::string& p, Act act) { return {lin(p + "fc1."), lin(p + "fc2."), act}; }
  rt::TokenMlp token_mlp(const std::string& p) {
    const auto& w1 = f.tensor_info(p + "fc1.weight");
    const auto& w2 = f.tensor_info(p + "fc2.weight");
    return {w1.data, t(p + "fc1.bias"), w2.data, t(p + "fc2.bias"), int(w1.shape[1]), int(w1.shape[0]),
            int(w2.shape[0])};
  }
  rt::Mha mha(const std::string& p) { return {lin(p, "in_proj_weight", "in_proj_bias"), lin(p + "out_proj.")}; }
  rt::Mixer mixer(const BlockDesc& b) {
    return {norm(b.prefix + "norm1."), norm(b.prefix + "norm2."), token_mlp(b.prefix + "tokens_mlp."),
            mlp(b.prefix + "channels_mlp.", Act::gelu_erf), b.tokens, b.width};
  }
};

Act act_of(Activation a) {
  switch (a) {
    case Activation::gelu: return Act::gelu_erf;
    case Activation::gelu_tanh: return Act::gelu_tanh;
    case Activation::silu: return Act::silu;
    default: return Act::none;
  }
}

bool ends_with(const std::string& s, const char* suffix) {
  const std::size_t n = std::strlen(suffix);
  return s.size() >= n && s.compare(s.size() - n, n, suffix) == 0;
}

}  // namespace

std::unique_ptr<BoundWeights> BoundWeights::bind(const ModelFile& f) {
  auto w = std::make_unique<BoundWeights>();
  Binder b{f, *w};
  for (const BlockDesc& blk : f.graph()) {
    const std::string& n = blk.name;
    rt::MixerEncoder* enc = blk.stage == Stage::agent_encoder ? &w->agents
                            : blk.stage == Stage::lane_encoder ? &w->lanes
                                                               : nullptr;
    switch (blk.stage) {
      case Stage::agent_encoder:
      case Stage::lane_encoder:
        if (ends_with(n, ".channel_pre_project")) enc->channel_pre = b.mlp(blk.prefix, act_of(blk.activation));
        else if (ends_with(n, ".token_pre_project")) enc->token_pre = b.token_mlp(blk.prefix);
        else if (blk.kind == BlockKind::mixer) enc->blocks.push_back(b.mixer(blk));
        else if (ends_with(n, ".type_emb")) enc->type_emb = b.lin(blk.prefix);
        else if (ends_with(n, ".speed_limit_emb")) enc->speed_emb = b.lin(blk.prefix);
        else if (ends_with(n, ".unknown_speed_emb")) enc->unknown_speed = b.t(blk.prefix + "weight");
        else if (ends_with(n, ".traffic_emb")) enc->traffic_emb = b.lin(blk.prefix);
        else if (ends_with(n, ".norm")) enc->norm = b.norm(blk.prefix);
        else if (ends_with(n, ".emb_project")) enc->emb_project = b.mlp(blk.prefix, act_of(blk.activation));
        else throw Error(f.name() + ": graph block '" + n + "' has no binding");
        break;
      case Stage::static_encoder: w->statics = b.mlp(blk.prefix, act_of(blk.activation)); break;
      case Stage::fusion:
        if (blk.kind == BlockKind::linear) w->pos_emb = b.lin(blk.prefix);
        else if (blk.kind == BlockKind::layer_norm) w->fusion_norm = b.norm(blk.prefix);
        else
          w->fusion.push_back({b.norm(blk.prefix + "norm1."), b.norm(blk.prefix + "norm2."), b.mha(blk.prefix + "attn."),
                               b.mlp(blk.prefix + "mlp.", Act::gelu_erf)});
        break;
      case Stage::route_encoder:
        if (ends_with(n, ".channel_pre_project")) w->route.channel_pre = b.mlp(blk.prefix, Act::gelu_erf);
        else if (ends_with(n, ".token_pre_project")) w->route.token_pre = b.token_mlp(blk.prefix);
        else if (blk.kind == BlockKind::mixer) w->route.blocks.push_back(b.mixer(blk));
        else if (blk.kind == BlockKind::layer_norm) w->route.norm = b.norm(blk.prefix);
        else w->route.emb_project = b.mlp(blk.prefix, Act::gelu_erf);
        break;
      case Stage::time_embedding:
        w->t_mlp0 = b.lin(blk.prefix + "mlp.0.");
        w->t_mlp2 = b.lin(blk.prefix + "mlp.2.");
        break;
      case Stage::denoiser:
        if (blk.kind == BlockKind::mlp) {
          w->preproj = b.mlp(blk.prefix, Act::gelu_erf);
        } else if (blk.kind == BlockKind::embedding) {
          w->token_embedding = b.t(blk.prefix + "weight");
        } else if (blk.kind == BlockKind::final_layer) {
          const std::string& p = blk.prefix;
          w->final_layer = {b.lin(p + "adaLN_modulation.1."), b.norm(p + "norm_final."), b.norm(p + "proj.0."),
                            b.norm(p + "proj.3."), b.lin(p + "proj.1."), b.lin(p + "proj.4.")};
        } else {
          const std::string& p = blk.prefix;
          rt::DitBlock d;
          d.ada = b.lin(p + "adaLN_modulation.1.");
          d.norm1 = b.norm(p + "norm1.");
          d.norm2 = b.norm(p + "norm2.");
          d.norm3 = b.norm(p + "norm3.");
          d.attn = b.mha(p + "attn.");
          d.cross = b.mha(p + "cross_attn.");
          if (blk.kind == BlockKind::dfp_dit) {
            d.mlp = b.mlp(p + "mlp.", Act::gelu_tanh);
          } else {
            d.norm4 = b.norm(p + "norm4.");
            d.mlp = b.mlp(p + "mlp1.", Act::gelu_tanh);
            d.mlp2 = b.mlp(p + "mlp2.", Act::gelu_tanh);
          }
          w->dit.push_back(std::move(d));
        }
        break;
    }
  }
  return w;
}

}  // namespace dfp
