// The seam between the executor and the kernels codegen/dfp-codegen writes
// for one model size. A KernelSet holds block functions in which every size
// is a compile-time constant; the Session picks the set whose signature
// equals the model's (Config::signature()) at load, and runs the generic
// path for any block the set leaves null. Each call struct carries pointers
// into the Session's arena and its thread team; a block function must split
// its work with team->split() so that no reduction order depends on the
// thread count (the tests compare both paths and both thread counts).
#pragma once

#include <cstdint>
#include <string_view>

#include "runtime/executor.h"

namespace dfp::gen {

// One DiT block (DFP: adaLN-Zero, self-attn, cross-attn, MLP; DP: gated
// self-attn + mlp1, then cross-attn and mlp2 without residuals) on
// h [rows][D], rows = branches * tokens. Row r's modulation vectors are row
// rowt[r] of `table` (ld table_ld floats: DFP shift1 scale1 gate1 shift2 ...
// gate3; DP the six of DP's DiTBlock).
struct DitCall {
  const rt::DitBlock* w;
  int branches, tokens, rows;
  float* h;
  const float* table;
  int table_ld;
  const int* rowt;
  const float* kv;                // [Nc][3D]: K in columns [D, 2D), V in [2D, 3D)
  int context;                    // Nc
  const float* kt;                // K^T [D][ldkt] (kernels::attention_kt), zero past column Nc
  int ldkt;                       // packed_ld(Nc)
  const std::uint8_t* key_mask;   // DP self-attention: [rows], 1 = absent neighbour; DFP: null
  float *a, *qkv, *q, *o, *hidden, *gates;  // scratch [rows][D], [rows][3D], [rows][D], [rows][D], [rows][4D], [rows][3D]
  float* const* attn_scratch;     // per team member, >= rows * ldkt floats
  Team* team;
};

// The final layer: out [rows][token_dim] from h, modulation (shift, scale)
// rows of `table` (ld 2D).
struct FinalCall {
  const rt::FinalLayer* w;
  int rows;
  const float* h;
  const float* table;
  const int* rowt;
  float *a, *hidden;  // [rows][D], [rows][4D]
  float* out;
  Team* team;
};

// The token half of a MixerBlock on one item x [tokens][channels], on the
// calling thread: x += W2 . gelu(W1 . norm1(x) + b1) + b2 (row biases).
struct MixerItemCall {
  const rt::Mixer* w;
  float* x;
  float* z;    // [tokens][channels]
  float* hid;  // [tokens][channels]
};

// One fusion block of the encoder (DP's SelfAttentionBlock) on
// x [tokens][D]: x += out_proj(attn(norm1(x) Wq, x Wk, x Wv, key_mask));
// x += mlp(norm2(x)) with GELU (erf). Keys and values are the
// un-normalised x; key_mask[j] = 1 ignores token j (mask[0] is 0).
struct FusionCall {
  const rt::FusionBlock* w;
  int tokens;
  float* x;
  const std::uint8_t* key_mask;
  float *z, *qkv, *o, *hidden;  // scratch [tokens][D], [tokens][3D], [tokens][D], [tokens][4D]
  float* const* attn_scratch;   // per slice, >= tokens floats
  Team* team;
};

struct KernelSet {
  const char* signature;  // Config::signature() of the sizes it was generated for
  const char* generator;  // "dfp-codegen <version>"
  void (*dit_block)(const DitCall&);
  void (*final_layer)(const FinalCall&);
  void (*mixer_tokens)(const MixerItemCall&);
  // Appended after the first version: a set that leaves it null (or an
  // older generator's aggregate initialiser) runs the generic fusion block.
  void (*fusion_block)(const FusionCall&) = nullptr;
};

// The set compiled in for `signature`, or nullptr.
const KernelSet* find(std::string_view signature);

// Every set compiled into this build (for dfp-inspect and the tests).
struct Registry {
  const KernelSet* const* sets;
  int count;
};
Registry registry();

}  // namespace dfp::gen
