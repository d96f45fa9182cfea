// The seam between the executor and the blocks. Each block (a mixer
// encoder's per-item stack, an encoder fusion block, a DiT block, the final
// layer, the denoiser's input MLP) is written once, in runtime/blocks/*.h,
// as a template on a policy: the generic policy (runtime/blocks/generic.h:
// run-time sizes, the dispatched kernels) or a generated one (codegen/:
// every size a constant, fixed-shape kernels compiled for one ISA). Both are
// reached through a KernelSet of block functions; the executor calls every
// block through one and never knows which it has.
//
// The block headers are compiled into baseline units (the generic set) and
// into units built with an ISA's -m flags (the generated sets), so their
// helpers are templates on the policy or `static` (internal linkage): no
// inline function compiled for one ISA can be picked by the linker for
// another.
//
// Each call struct carries pointers into the session's arena and its thread
// team. A block splits its work with team->split() so that no reduction
// order depends on the thread count (the tests compare both kinds of set and
// both thread counts).
#pragma once

#include <cstdint>

#include "kernels/kernels.h"
#include "runtime/blocks/weights.h"

namespace dfp {
class Team;
struct Config;
}

namespace dfp::blocks {

// The model's sizes as the blocks use them (the generic policy's sizes; a
// generated set has the same numbers as constants).
struct Dims {
  int D = 0, heads = 0, dh = 0;
  int context = 0;   // Nc: encoder tokens, cross-attention keys
  int tokens = 0;    // denoiser tokens per branch (DFP N, DP P)
  int token_dim = 0; // final layer output width
  float scale = 0;   // 1 / sqrt(dh), as float(1 / sqrt(double(dh)))
  bool dp = false;   // DP's DiT block (else DFP's)
};
Dims dims_of(const Config& c);

// A linear layer's arguments over all its columns: `rows` rows of x (stride
// ldx), the A side as they are or normalised by `norm`, into y (stride ldy).
static inline kernels::LinearArgs linear_args(int rows, const float* x, int ldx, const kernels::RowNorm* norm,
                                              const kernels::PackedLinear& w, float* y, int ldy) {
  kernels::LinearArgs a;
  a.m = rows;
  a.x = x;
  a.ldx = ldx;
  a.norm = norm;
  a.w = w;
  a.y = y;
  a.ldy = ldy;
  a.n0 = 0;
  a.n1 = w.n;
  return a;
}
static inline kernels::LinearArgs linear_args(int rows, const float* x, int ldx, const kernels::RowNorm* norm,
                                              const rt::Lin& l, float* y, int ldy) {
  return linear_args(rows, x, ldx, norm, l.p, y, ldy);
}

// f(r0, r1) over the runs [r0, r1) of rows [0, rows) that share a table row
// (rowt[r] equal): the modulated LayerNorms take one call per run.
template <class F>
void for_each_run(int rows, const int* rowt, F&& f) {
  for (int r0 = 0; r0 < rows;) {
    int r1 = r0 + 1;
    while (r1 < rows && rowt[r1] == rowt[r0]) ++r1;
    f(r0, r1);
    r0 = r1;
  }
}

// The per-item part of a mixer encoder (agents, lanes or the route) on
// items [0, items): feat [items][steps][features] -> channel MLP ->
// token MLP -> the mixer blocks -> mean over the tokens = pooled [items][C].
struct MixerSizes {
  int steps = 0, features = 0, tokens = 0, channels = 0;
  // Floats of scratch one team member needs (MixerCall::scratch).
  int scratch() const;
};
struct MixerCall {
  const rt::MixerEncoder* w;
  const MixerSizes* sizes;
  int items;
  const float* feat;
  float* pooled;
  float* const* scratch;  // per team member, MixerSizes::scratch() floats each
  Team* team;
};

// One encoder fusion block (DP's SelfAttentionBlock) on x [tokens][D]:
// x += out_proj(attn(norm1(x) Wq, x Wk, x Wv, key_mask)); x += mlp(norm2(x))
// with GELU (erf). Keys and values are the un-normalised x; key_mask[j] = 1
// ignores token j (mask[0] is 0).
struct FusionCall {
  const rt::FusionBlock* w;
  const Dims* dims;
  int tokens;
  float* x;
  const std::uint8_t* key_mask;
  float *qkv, *o, *hidden;      // scratch [tokens][3D], [tokens][D], [tokens][4D]
  float* const* attn_scratch;   // per team member, >= tokens floats
  Team* team;
};

// One DiT block (DFP: adaLN-Zero, self-attn, cross-attn, MLP; DP: gated
// self-attn + mlp1, then cross-attn and mlp2 without residuals) on
// h [rows][D], rows = branches * tokens. Row r's modulation vectors are row
// rowt[r] of `table` (ld table_ld floats: DFP shift1 scale1 gate1 shift2 ...
// gate3; DP the six of DP's DiTBlock, every row the same table row).
struct DitCall {
  const rt::DitBlock* w;
  const Dims* dims;
  int branches, tokens, rows;
  float* h;
  const float* table;
  int table_ld;
  const int* rowt;
  const float* kv;                // [Nc][3D]: K in columns [D, 2D), V in [2D, 3D)
  const float* kt;                // K^T [D][ldkt] (kernels::attention_kt), zero past column Nc
  int ldkt;                       // packed_ld(Nc)
  const std::uint8_t* key_mask;   // DP self-attention: [rows], 1 = absent neighbour, per group of `tokens` rows; DFP: null
  float *qkv, *q, *o, *hidden;    // scratch [rows][3D], [rows][D], [rows][D], [rows][4D]
  const float* gates;             // DFP: [rows][3D], gate1 gate2 gate3 of each row
  float* const* attn_scratch;     // per team member, >= rows * ldkt floats
  Team* team;
};

// The final layer: out [rows][token_dim] from h, modulation (shift, scale)
// rows of `table` (ld 2D).
struct FinalCall {
  const rt::FinalLayer* w;
  const Dims* dims;
  int rows;
  const float* h;
  const float* table;
  const int* rowt;
  float *a, *hidden;  // scratch [rows][D], [rows][4D]
  float* out;
  Team* team;
};

// The denoiser's input MLP (preproj, Mlp(token_dim -> 512 -> D, GELU)) on
// `rows` rows of x [rows][token_dim] -> y [rows][D].
struct PreprojCall {
  const rt::Mlp* w;
  int rows;
  const float* x;
  float* hidden;  // scratch [rows][512]
  float* y;
  Team* team;
};

struct MmditCall;   // runtime/blocks/mmdit.h (Flow Planner)
struct FpTailCall;

// One fixed-shape kernel of a generated set, as the set's blocks call it
// (tests/codegen/test_linears.cpp runs each against the reference): the
// scope and site (runtime/blocks/sites.inc), the template's row key, M (0:
// rows at run time), K, N, the register tile, the A side, activation,
// store, LDB (0: panels).
struct FixedLinear {
  const char *scope, *site;
  int rows, m, k, n, mr, nv;
  kernels::ASide a;
  kernels::Act act;
  kernels::Store store;
  int ldb;
  void (*run)(const kernels::LinearArgs&);
};

struct KernelSet {
  const char* signature;  // Config::signature() of the sizes it was made for; "" for the generic set
  const char* generator;  // "dfp-codegen <version>", or "generic"
  const char* isa;        // the ISA path it was compiled for ("" for the generic set: the dispatched one)
  void (*agents)(const MixerCall&);
  void (*lanes)(const MixerCall&);
  void (*route)(const MixerCall&);
  void (*fusion_block)(const FusionCall&);
  void (*dit_block)(const DitCall&);
  void (*final_layer)(const FinalCall&);
  void (*preproj)(const PreprojCall&);
  // Flow Planner's decoder: nb CFG branches' MMDiT block, and the tail after
  // the last (runtime/blocks/mmdit.h). A generated set has these only for a
  // Flow Planner model and dit_block only for DFP and DP (null otherwise).
  void (*mmdit_block)(const MmditCall* calls, int nb);
  void (*fp_tail)(const FpTailCall* calls, int nb);
  // A generated set's fixed-shape kernels (none in the generic set).
  const FixedLinear* linears;
  int linear_count;
};

// The generic set: run-time sizes, the dispatched kernels (runtime/blocks/generic.cpp).
const KernelSet& generic_set();

}  // namespace dfp::blocks
