#include "runtime/core/weights.h"

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "model/graph.h"
#include <dfp/error.h>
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
  // bias nullptr: a Linear without one (Flow Planner's joint-attention
  // projections). order (optional, n entries): output column c of the bound
  // layer is row order[c] of the stored weight and bias (the same dot
  // products, in another column order).
  rt::Lin lin(const std::string& p, const char* weight = "weight", const char* bias = "bias",
              const std::vector<int>* order = nullptr) {
    const auto& info = f.tensor_info(p + weight);
    const int n = int(info.shape[0]), k = int(info.shape[1]);
    const float* b = bias ? t(p + bias) : nullptr;
    const float* wf = info.data;
    const std::uint16_t* wb = info.bf16 ? info.bf16 : info.f16;  // 16-bit values: bf16 or fp16
    std::vector<float> wf_rows;
    std::vector<std::uint16_t> wb_rows;
    if (order) {
      const std::size_t K = std::size_t(k);
      if (wb) {
        wb_rows.resize(std::size_t(n) * K);
        for (int c = 0; c < n; ++c)
          std::copy(wb + std::size_t((*order)[std::size_t(c)]) * K, wb + std::size_t((*order)[std::size_t(c)] + 1) * K,
                    wb_rows.begin() + std::ptrdiff_t(std::size_t(c) * K));
        wb = wb_rows.data();
      } else {
        wf_rows.resize(std::size_t(n) * K);
        for (int c = 0; c < n; ++c)
          std::copy(wf + std::size_t((*order)[std::size_t(c)]) * K, wf + std::size_t((*order)[std::size_t(c)] + 1) * K,
                    wf_rows.begin() + std::ptrdiff_t(std::size_t(c) * K));
        wf = wf_rows.data();
      }
      if (b) {
        AlignedFloats bb(std::size_t(n), ("reordered bias of '" + p + "'").c_str());
        for (int c = 0; c < n; ++c) bb.data()[c] = b[(*order)[std::size_t(c)]];
        b = bb.data();
        w.packed.push_back(std::move(bb));
      }
    }
    rt::Lin l;
    if (wb) {  // bf16 or fp16 GEMM inputs (kernels/bf16.h, kernels/f16.h)
      const bool bf = info.bf16 != nullptr;
      const std::uint16_t* v = wb;
      const char* type = bf ? "bf16" : "fp16";
      if (bf ? w.bf16_path != kernels::Bf16Path::emulated : w.f16_path == kernels::F16Path::fmlal) {
        // The native kernel's panels: bf16 k-pairs (avx512bf16, bfdot) or fp16 (fmlal).
        const std::size_t values = bf ? kernels::packed_size_bf16(n, k) : kernels::packed_size(n, k);
        AlignedFloats buf((values + 1) / 2, ("packed " + std::string(type) + " weights of '" + p + weight + "'").c_str());
        auto* panels = reinterpret_cast<std::uint16_t*>(buf.data());
        (bf ? kernels::pack_linear_bf16 : kernels::pack_linear_f16)(v, n, k, panels);
        l.p = kernels::panels(nullptr, b, k, n);
        (bf ? l.p.wt_bf16 : l.p.wt_f16) = panels;
        w.packed.push_back(std::move(buf));
      } else {  // emulated: the values as fp32 panels
        AlignedFloats buf(kernels::packed_size(n, k), ("packed weights of '" + p + weight + "'").c_str());
        (bf ? kernels::pack_linear_bf16_as_f32 : kernels::pack_linear_f16_as_f32)(v, n, k, buf.data());
        l.p = kernels::panels(buf.data(), b, k, n);
        w.packed.push_back(std::move(buf));
      }
      (bf ? l.p.bf16_input : l.p.f16_input) = true;
      ++(bf ? w.bf16_linears : w.f16_linears);
      return l;
    }
    AlignedFloats buf(kernels::packed_size(n, k), ("packed weights of '" + p + weight + "'").c_str());
    kernels::pack_linear(wf, n, k, buf.data());
    l.p = kernels::panels(buf.data(), b, k, n);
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
  rt::FusionBlock self_attention(const std::string& p, Act act) {
    return {norm(p + "norm1."), norm(p + "norm2."), mha(p + "attn."), mlp(p + "mlp.", act)};
  }
  rt::MmditBlock mmdit(const std::string& p, int heads) {
    rt::MmditBlock m;
    for (int i = 0; i < 3; ++i) {
      const std::string s = std::to_string(i);
      m.gate[i] = lin(p + "modalities_gate_proj." + s + ".1.");
      m.attn_cond[i] = lin(p + "attn_layernorms." + s + ".to_cond.1.");
      m.ff_cond[i] = lin(p + "ff_layernorms." + s + ".to_cond.1.");
      m.in_proj[i] = lin(p + "joint_attn.in_proj." + s + ".", "weight", nullptr);
      m.out_proj[i] = lin(p + "joint_attn.out_proj." + s + ".", "weight", nullptr);
      const std::string f = p + "feedforwards." + s + ".ffn.";
      m.ffn[i] = {lin(f + "0."), lin(f + "3."), Act::gelu_erf};
    }
    // gen_taus's output column j * heads + h (token j, head h) bound as
    // column h * tokens + j: each head's taus contiguous (mmdit.h step 3).
    const int n = int(f.tensor_info(p + "joint_attn.gen_taus.weight").shape[0]);
    std::vector<int> order(static_cast<std::size_t>(n));
    for (int h = 0; h < heads; ++h)
      for (int j = 0; j < n / heads; ++j) order[std::size_t(h * (n / heads) + j)] = j * heads + h;
    m.gen_taus = lin(p + "joint_attn.gen_taus.", "weight", "bias", &order);
    return m;
  }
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

// A block of a mixer encoder (agents, lanes, route), by its role.
void bind_mixer_encoder(Binder& b, const BlockDesc& blk, rt::MixerEncoder& enc) {
  const std::string& p = blk.prefix;
  switch (blk.role) {
    case Role::channel_pre_project: enc.channel_pre = b.mlp(p, act_of(blk.activation)); break;
    case Role::token_pre_project: enc.token_pre = b.token_mlp(p); break;
    case Role::mixer: enc.blocks.push_back(b.mixer(blk)); break;
    case Role::type_emb: enc.type_emb = b.lin(p); break;
    case Role::speed_limit_emb: enc.speed_emb = b.lin(p); break;
    case Role::unknown_speed_emb: enc.unknown_speed = b.t(p + "weight"); break;
    case Role::traffic_emb: enc.traffic_emb = b.lin(p); break;
    case Role::norm: enc.norm = b.norm(p); break;
    case Role::emb_project: enc.emb_project = b.mlp(p, act_of(blk.activation)); break;
    default: break;  // the caller lists the roles of a mixer encoder
  }
}

}  // namespace

// Each block is bound by what it is (its stage and role, model/graph.h), its
// tensors found by name under its prefix (the loader has checked every one
// against the shape this code expects); a block of a role this code does not
// bind is an error, never skipped.
std::unique_ptr<BoundWeights> BoundWeights::bind(const ModelFile& f) {
  auto w = std::make_unique<BoundWeights>();
  w->precision = f.precision();
  if (w->precision.any_bf16()) w->bf16_path = kernels::bf16_path();
  if (w->precision.any_f16()) w->f16_path = kernels::f16_path();
  Binder b{f, *w};
  for (const BlockDesc& blk : f.graph()) {
    const std::string& p = blk.prefix;
    rt::MixerEncoder* enc = blk.stage == Stage::agent_encoder   ? &w->agents
                            : blk.stage == Stage::lane_encoder  ? &w->lanes
                            : blk.stage == Stage::route_encoder ? &w->route
                                                                : nullptr;
    auto unbound = [&]() {
      return Error(f.name() + ": graph block '" + blk.name + "' (" + stage_name(blk.stage) + ", " +
                   role_name(blk.role) + ") has no binding");
    };
    switch (blk.role) {
      case Role::channel_pre_project:
      case Role::token_pre_project:
      case Role::mixer:
      case Role::type_emb:
      case Role::speed_limit_emb:
      case Role::unknown_speed_emb:
      case Role::traffic_emb:
      case Role::norm:
      case Role::emb_project:
        if (!enc) throw unbound();
        bind_mixer_encoder(b, blk, *enc);
        break;
      case Role::projection: w->statics = b.mlp(p, act_of(blk.activation)); break;
      case Role::pos_emb: w->pos_emb = b.lin(p); break;
      case Role::fusion_block: w->fusion.push_back(b.self_attention(p, act_of(blk.activation))); break;
      // Flow Planner's decoder.
      case Role::mmdit_block: w->fp.blocks.push_back(b.mmdit(p, blk.heads)); break;
      case Role::rms_norm: w->fp.rms[blk.index] = b.t(p + "g"); break;
      case Role::modality_in_proj:
        w->fp.in_proj[blk.index] = b.lin(p);
        w->fp.has_in_proj = true;
        break;
      case Role::post_fusion: w->fp.post = b.self_attention(p, act_of(blk.activation)); break;
      case Role::pooled_norm: w->fp.pooled_norm = b.norm(p); break;
      case Role::pooled_mlp: w->fp.pooled_mlp = b.mlp(p, act_of(blk.activation)); break;
      case Role::cfg_embedding: w->fp.cfg_embedding = b.t(p + "weight"); break;
      case Role::action_embedding: w->fp.action_pe = b.t(p + "action_pe"); break;
      case Role::fusion_norm: w->fusion_norm = b.norm(p); break;
      case Role::t_embedder:
        w->t_mlp0 = b.lin(p + "mlp.0.");
        w->t_mlp2 = b.lin(p + "mlp.2.");
        break;
      case Role::preproj: w->preproj = b.mlp(p, act_of(blk.activation)); break;
      case Role::token_embedding: w->token_embedding = b.t(p + "weight"); break;
      case Role::final_layer:
        w->final_layer = {b.lin(p + "adaLN_modulation.1."), b.norm(p + "norm_final."), b.norm(p + "proj.0."),
                          b.norm(p + "proj.3."), b.lin(p + "proj.1."), b.lin(p + "proj.4.")};
        break;
      case Role::dit_block: {
        rt::DitBlock d;
        d.ada = b.lin(p + "adaLN_modulation.1.");
        d.norm1 = b.norm(p + "norm1.");
        d.norm2 = b.norm(p + "norm2.");
        d.norm3 = b.norm(p + "norm3.");
        d.attn = b.mha(p + "attn.");
        d.cross = b.mha(p + "cross_attn.");
        if (blk.kind == BlockKind::dfp_dit) {
          d.mlp = b.mlp(p + "mlp.", act_of(blk.activation));
        } else {
          d.norm4 = b.norm(p + "norm4.");
          d.mlp = b.mlp(p + "mlp1.", act_of(blk.activation));
          d.mlp2 = b.mlp(p + "mlp2.", act_of(blk.activation));
        }
        w->dit.push_back(std::move(d));
        break;
      }
      default: throw unbound();
    }
  }
  // Every weight the file stores in bf16 or fp16 went through a GEMM of that type.
  int want[2] = {0, 0};
  for (const GemmWeight& g : gemm_weights(f.config())) {
    want[0] += w->precision.of(g.part) == WeightType::bf16;
    want[1] += w->precision.of(g.part) == WeightType::f16;
  }
  if (w->bf16_linears != want[0] || w->f16_linears != want[1])
    throw Error(f.name() + ": internal: " + std::to_string(w->bf16_linears) + " linear layers bound with bf16 inputs and " +
                std::to_string(w->f16_linears) + " with fp16 ones, expected " + std::to_string(want[0]) + " and " +
                std::to_string(want[1]));
  return w;
}

}  // namespace dfp
