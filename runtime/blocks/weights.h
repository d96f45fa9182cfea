// The bound parameters of each block: packed Linear weights (kernels::
// PackedLinear panels made at load) and pointers into the mapped model file
// for norms and embeddings. Filled by runtime/core/weights.cpp, read by the
// blocks. Internal to the runtime (not installed).
#pragma once

#include <vector>

#include "kernels/kernels.h"

namespace dfp::rt {

struct Norm {
  const float* w = nullptr;
  const float* b = nullptr;
  int n = 0;
};
struct Lin {
  kernels::PackedLinear p;
};
struct Mlp {
  Lin fc1, fc2;
  kernels::Act act = kernels::Act::gelu_erf;
};
// An MLP over the token axis, run as W . Z on a [tokens][channels] item:
// the weights [out][in] are the left operand as stored (no transposes of the
// activations), the biases are per output row.
struct TokenMlp {
  const float *w1 = nullptr, *b1 = nullptr, *w2 = nullptr, *b2 = nullptr;
  int in = 0, hidden = 0, out = 0;
};
struct Mixer {
  Norm norm1, norm2;
  TokenMlp tokens;
  Mlp channels;
  int n_tokens = 0, n_channels = 0;
};
struct Mha {
  Lin in;   // in_proj, N = 3D: columns [0, D) q, [D, 2D) k, [2D, 3D) v
  Lin out;  // out_proj
};
// A mixer encoder (agents, lanes, the route): per item, the channel MLP over
// its steps, the token MLP to the mixer's tokens, the mixer blocks; then,
// over every item at once, its side embeddings, the norm and emb_project.
struct MixerEncoder {
  Mlp channel_pre;
  TokenMlp token_pre;
  std::vector<Mixer> blocks;
  Lin type_emb;                           // agents
  Lin speed_emb, traffic_emb;             // lanes
  const float* unknown_speed = nullptr;   // lanes [128]
  Norm norm;
  Mlp emb_project;
};
struct FusionBlock {
  Norm norm1, norm2;
  Mha attn;
  Mlp mlp;
};
struct DitBlock {
  Lin ada;  // adaLN_modulation.1
  Norm norm1, norm2, norm3, norm4;
  Mha attn, cross;
  Mlp mlp, mlp2;  // DFP: mlp; DP: mlp1 (in mlp), mlp2
};
struct FinalLayer {
  Lin ada;
  Norm norm_final, proj0, proj3;
  Lin proj1, proj4;
};

}  // namespace dfp::rt
