// The generic executor: the model's graph run block by block on the SIMD
// kernels, for any sizes. Internal to the runtime (not installed).
//
// BoundWeights holds every Linear packed once at load (W^T panels the GEMM
// streams) and pointers into the mapped file for norms and embeddings.
// Session owns every buffer one plan needs, sized at construction for the
// worst case (every slot valid), so plan() itself allocates nothing.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "kernels/kernels.h"
#include "model/config.h"
#include "model/graph.h"
#include "runtime/planner.h"
#include "runtime/schedule.h"
#include "runtime/team.h"

namespace dfp {

class ModelFile;

// 64-byte aligned float storage.
class AlignedFloats {
 public:
  AlignedFloats() = default;
  explicit AlignedFloats(std::size_t n);
  AlignedFloats(AlignedFloats&& o) noexcept : p_(o.p_), n_(o.n_) { o.p_ = nullptr, o.n_ = 0; }
  AlignedFloats& operator=(AlignedFloats&& o) noexcept;
  ~AlignedFloats();
  float* data() { return p_; }
  const float* data() const { return p_; }
  std::size_t size() const { return n_; }

 private:
  float* p_ = nullptr;
  std::size_t n_ = 0;
};

namespace rt {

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

}  // namespace rt

struct BoundWeights {
  rt::MixerEncoder agents, lanes;
  rt::Mlp statics;
  rt::Lin pos_emb;
  std::vector<rt::FusionBlock> fusion;
  rt::Norm fusion_norm;
  rt::Mlp route_channel_pre;
  rt::TokenMlp route_token_pre;
  rt::Mixer route_mixer;
  rt::Norm route_norm;
  rt::Mlp route_emb;
  rt::Lin t_mlp0, t_mlp2;
  rt::Mlp preproj;
  const float* token_embedding = nullptr;  // DFP pos_embedding [N, D]; DP agent_embedding [2, D]
  std::vector<rt::DitBlock> dit;
  rt::FinalLayer final_layer;

  std::vector<AlignedFloats> packed;  // storage of every packed W^T

  // Walks the model file's graph and binds every block's parameters.
  static std::unique_ptr<BoundWeights> bind(const ModelFile& f);
};

namespace gen {
struct KernelSet;
struct DitCall;
}  // namespace gen

class Session {
 public:
  Session(std::shared_ptr<const Model> model, const PlannerOptions& options, const std::vector<int>& cores);
  ~Session();
  void plan(const Scene& scene, const PlanOptions& options, Plan& out);
  void encode(const Scene& scene, const PlanOptions& options);
  void denoise(const PlanOptions& options, Plan& out);
  int threads() const { return team_.size(); }
  const std::vector<int>& cores() const { return team_.cores(); }
  const Team& team() const { return team_; }
  int max_steps() const { return max_steps_; }
  const char* kernel_path() const;

 private:
  struct Buffers;
  void normalise(const Scene& scene);
  void run_encoder();
  void route();
  // Time embedding y = r + t_embedder(t) and SiLU(y) for `rows` times.
  void condition(int rows, const double* t);
  int ada_width() const;
  gen::DitCall dit_call(std::size_t block, int r0, int branches, int tokens, const int* rowt,
                        const std::uint8_t* key_mask, Team& team, int member);
  float* block_table(std::size_t block);
  void modulation_tables(int rows);
  void layernorm_modulated(int m, const float* h, const rt::Norm& w, const float* table, int ld, int shift,
                           const int* rowt, float* out);
  void denoise_dfp(int branches, const float* x, const int* rowt, float* out);
  bool by_branch(int branches) const;
  void copy_gates(std::size_t block, int r0, int rows, const int* rowt);
  void generated_rows(int r0, int rows, const int* rowt, float* out, Team& team, int member);
  void denoise_dp(const float* x, int tidx, float* out);
  void final_layer(int m, const int* rowt, float* out);
  void mixer_encoder(const rt::MixerEncoder& w, int items, int steps, int features, float* out);
  void mixer_item(const rt::Mixer& w, float* x, float* z, float* hid);
  void token_mlp(const rt::TokenMlp& w, int channels, const float* z, float* hid, float* y, bool accumulate);
  void mlp(int m, const float* x, int ldx, const rt::Mlp& w, float* y, int ldy, const kernels::Epilogue& e2);
  void linear(int m, const float* x, int ldx, const rt::Lin& w, const kernels::Epilogue& e, float* y, int ldy,
              int n0, int n1);
  // One thread's share of linear() over rows [0, m), all columns.
  static void linear_rows(int m, const float* x, int ldx, const rt::Lin& w, const kernels::Epilogue& e, float* y,
                          int ldy);
  void layernorm(int m, const float* x, int ldx, const rt::Norm& w, const float* shift, const float* scale, int ldm,
                 float* y, int ldy);
  // Cross-attention of m query rows over block `blk`'s cached K^T and V.
  void cross_attention(std::size_t blk, int m, const float* q, float* o);
  // K and V of C for block `blk` (b.kv), and K^T (b.kt).
  void cross_kv(std::size_t blk);
  void attention(int groups, int lq, int lk, const float* q, int ldq, const float* k, int ldk, const float* v,
                 int ldv, const std::uint8_t* key_mask, float* o, int ldo, bool shared_kv);

  std::shared_ptr<const Model> model_;
  const Config& c_;
  const BoundWeights& w_;
  Team team_;
  // One one-member team per member of team_ (no threads): the team a member
  // passes to the generated blocks when it runs a whole branch alone.
  std::vector<std::unique_ptr<Team>> solo_;
  std::unique_ptr<Buffers> b_;
  bool encoded_ = false;
  bool recompute_ = false;  // PlannerOptions::recompute
  int max_steps_ = 0;
  int table_rows_ = 0;      // rows of the modulation tables
  Schedule sched_;
  const gen::KernelSet* gen_ = nullptr;  // generated kernels for this signature, if any
};

}  // namespace dfp
