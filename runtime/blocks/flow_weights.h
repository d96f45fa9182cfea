// The bound parameters of Flow Planner's decoder blocks (runtime/blocks/
// mmdit.h): packed Linear weights, and pointers into the mapped model file
// for the RMSNorm gains and the embeddings. Filled by runtime/core/weights.cpp.
#pragma once

#include <vector>

#include "runtime/blocks/weights.h"

namespace dfp::rt {

// One MMDiT block; index m is the modality (0 agents + static, 1 lanes,
// 2 trajectory chunks).
struct MmditBlock {
  Lin gate[3], attn_cond[3], ff_cond[3];  // D -> 2 w_m each (on SiLU of the condition)
  Lin in_proj[3];                         // w_m -> 3I, no bias
  Lin out_proj[3];                        // I -> w_m, no bias
  Lin gen_taus;                           // I -> N heads
  Mlp ffn[3];                             // ffn.0, ffn.3 (GELU erf)
};

// The decoder around the blocks.
struct FpDecoder {
  std::vector<MmditBlock> blocks;
  const float* rms[3] = {nullptr, nullptr, nullptr};  // dit.norms.m.g
  bool has_in_proj = false;                           // E != D
  Lin in_proj[2];                                     // agents_in_proj, lane_in_proj
  FusionBlock post;                                   // post_fusion.attend
  Norm pooled_norm;                                   // post_fusion.norm
  Mlp pooled_mlp;                                     // post_fusion.mlp
  const float* cfg_embedding = nullptr;               // [2][D]
  const float* action_pe = nullptr;                   // [K][D]
};

}  // namespace dfp::rt
