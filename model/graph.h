// The graph of a DFP, DP or Flow Planner network: the ordered blocks (and the
// ops inside each, in the order they compute) that the weights are bound by
// and the generator specialises. It is built here from the sizes, written into
// the model file, and checked at load against what this code builds — a file
// never tells the runtime what to run.
//
// It is the one description of the network's tensors too: each op names the
// weights it reads, with their PyTorch shapes, and expected_tensors()
// (model/config.h) is a walk over the graph that lists every op's tensors in
// state_dict() order — the order of the model file's tensors and of its
// weights checksum. That order is PyTorch's module tree (a module's children
// in the order its __init__ registers them), which is not always the order
// the ops compute in (a DiT block computes adaLN_modulation first, registers
// it last); the builder names those modules and their registration order
// (ModuleOrder), the walk sorts by it, and every other module's children come
// in the order the graph's ops first read them.
#pragma once

#include <string>
#include <vector>

#include "model/config.h"

namespace dfp {

// Values equal the schema's enums (schema/dfp_model.fbs).
enum class Stage : int { agent_encoder, static_encoder, lane_encoder, fusion, route_encoder, time_embedding, denoiser };
enum class BlockKind : int {
  mlp, linear, layer_norm, mixer, self_attention, dfp_dit, dp_dit, final_layer, timestep_embedder, embedding,
  mmdit, rms_norm  // Flow Planner
};
enum class OpKind : int {
  linear, mlp, layer_norm, modulate, attention, gelu, gelu_tanh, silu, residual, gated_residual,
  transpose, mean_tokens, add, embedding, timestep_features,
  rms_norm, joint_attention  // Flow Planner
};
enum class Activation : int { none, gelu, gelu_tanh, silu };
// What a block is within its stage: the binding of the weights and the
// generator switch on it (never on names).
enum class Role : int {
  channel_pre_project, token_pre_project, mixer, type_emb, speed_limit_emb, unknown_speed_emb, traffic_emb, norm,
  emb_project,                          // a mixer encoder (agents, lanes, route)
  projection,                           // the static objects' MLP
  pos_emb, fusion_block, fusion_norm,   // fusion
  t_embedder,                           // time embedding
  preproj, token_embedding, dit_block, final_layer,  // denoiser
  // Flow Planner's decoder (FLOW_PLANNER.md 4): the MMDiT blocks, the
  // per-modality RMSNorm (index = modality), the E -> D in-projections
  // (index 0 agents, 1 lanes), the PostFusion attention block, its pooled
  // norm and MLP, the CFG flag and action position embeddings.
  mmdit_block, rms_norm, modality_in_proj, post_fusion, pooled_norm, pooled_mlp, cfg_embedding, action_embedding
};
const char* role_name(Role r);

const char* stage_name(Stage s);
const char* block_kind_name(BlockKind k);
const char* op_kind_name(OpKind k);

struct OpDesc {
  OpKind kind;
  std::string param;      // relative to the block prefix
  std::vector<int> dims;
  // The weights the op reads: names relative to the block prefix, PyTorch
  // shapes (a Linear's weight [out, in]). Derived from the sizes like the rest
  // of the graph and not stored in the model file.
  std::vector<TensorSpec> tensors = {};
  bool operator==(const OpDesc&) const = default;
};

struct BlockDesc {
  std::string name;
  Stage stage;
  BlockKind kind;
  Role role;
  int index = 0;  // the i of mixer i, fusion block i, DiT block i; else 0
  std::string prefix;
  int tokens = 0, width = 0, hidden = 0, out = 0, heads = 0;
  Activation activation = Activation::none;
  std::vector<OpDesc> ops;
  bool operator==(const BlockDesc&) const = default;
};

// A PyTorch module whose children register in another order than the one in
// which the graph's ops first read them: its path (a block prefix's form,
// "model_decoder.", or "" for the root) and its children's names in
// registration order.
struct ModuleOrder {
  std::string module;
  std::vector<std::string> children;
};

// The graph of these sizes; with `registration`, also the modules whose
// registration order the tensor walk needs (expected_tensors() uses both).
std::vector<BlockDesc> build_graph(const Config& c, std::vector<ModuleOrder>* registration = nullptr);

}  // namespace dfp
